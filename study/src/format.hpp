// Number formatting shared by the study's tables, file names and report.
#pragma once

#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <string>

namespace peridyn::study::detail {

// Up to `precision` significant digits, "n/a" when not finite.
inline std::string num(double v, int precision = 4) {
    if (!std::isfinite(v)) return "n/a";
    std::ostringstream os;
    os.precision(precision);
    os << v;
    return os.str();
}

// `decimals` after the point, "n/a" when not finite, never "-0.0".
inline std::string fixed(double v, int decimals) {
    if (!std::isfinite(v)) return "n/a";
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
    if (buf[0] == '-' && std::strspn(buf + 1, "0.") == std::strlen(buf + 1)) return buf + 1;
    return buf;
}

// A CSV cell as the tables write it (10 significant digits).
template <class T>
std::string cell(const T& v) {
    std::ostringstream os;
    os.precision(10);
    os << v;
    return os.str();
}

}  // namespace peridyn::study::detail
