#include "peridyn/crack_path.hpp"

#include <cmath>
#include <map>
#include <numbers>
#include <utility>

namespace peridyn {

CrackPath trace_crack(const ParticleState& s, double y_start, double band, double threshold,
                      double fit_length) {
    CrackPath path;
    double y_max = y_start;
    for (double y : s.y) y_max = std::max(y_max, y);
    const int bands = static_cast<int>(std::ceil((y_max - y_start) / band)) + 1;
    std::vector<double> sum_x(bands, 0.0), sum_y(bands, 0.0);
    std::vector<int> count(bands, 0);
    for (std::size_t i = 0; i < s.x.size(); ++i) {
        if (s.damage[i] < threshold || s.y[i] < y_start) continue;
        const int k = static_cast<int>((s.y[i] - y_start) / band);
        if (k < 0 || k >= bands) continue;
        sum_x[k] += s.x[i];
        sum_y[k] += s.y[i];
        ++count[k];
    }
    // The line may start a couple of bands above y_start (the first row above a
    // notch tip loses only part of its family) and ends at the first gap of two bands.
    int gap = 0;
    for (int k = 0; k < bands; ++k) {
        if (count[k] == 0) {
            if (path.points.empty() ? k >= 2 : ++gap >= 2) break;
            continue;
        }
        gap = 0;
        CrackPoint p{sum_x[k] / count[k], sum_y[k] / count[k], count[k]};
        path.points.push_back(p);
        path.max_abs_x_m = std::max(path.max_abs_x_m, std::fabs(p.x_m));
        path.top_y_m = p.y_m;
    }
    // Least squares x = a + b (y - y_start) over the first fit_length of the path.
    double n = 0, sy = 0, sx = 0, syy = 0, sxy = 0;
    for (const auto& p : path.points) {
        if (p.y_m - y_start > fit_length) break;
        const double dy = p.y_m - y_start;
        n += 1, sy += dy, sx += p.x_m, syy += dy * dy, sxy += dy * p.x_m;
    }
    if (n >= 2 && n * syy - sy * sy > 0) {
        const double slope = (n * sxy - sy * sx) / (n * syy - sy * sy);
        path.angle_at_start_deg = std::atan(slope) * 180.0 / std::numbers::pi;
    }
    return path;
}

NotchTipMixity notch_tip_mixity(const ParticleState& s, double tip_y, double h, double depth) {
    // Pair particles by their lattice site: left at x = -h/2, right at x = +h/2, same (y, z).
    std::map<std::pair<long long, long long>, std::size_t> left;
    auto key = [&](std::size_t i) {
        return std::make_pair(std::llround(s.y[i] / (0.5 * h)), std::llround(s.z[i] / (0.5 * h)));
    };
    auto in_band = [&](std::size_t i) { return s.y[i] < tip_y && s.y[i] >= tip_y - depth; };
    for (std::size_t i = 0; i < s.x.size(); ++i)
        if (in_band(i) && std::fabs(s.x[i] + 0.5 * h) < 1e-3 * h) left[key(i)] = i;
    NotchTipMixity m;
    for (std::size_t i = 0; i < s.x.size(); ++i) {
        if (!in_band(i) || std::fabs(s.x[i] - 0.5 * h) >= 1e-3 * h) continue;
        const auto it = left.find(key(i));
        if (it == left.end()) continue;
        m.opening_m += s.ux[i] - s.ux[it->second];
        m.sliding_m += s.uy[i] - s.uy[it->second];
        ++m.pairs;
    }
    if (m.pairs > 0) {
        m.opening_m /= m.pairs;
        m.sliding_m /= m.pairs;
    }
    return m;
}

double mts_kink_angle_deg(double r) {
    if (r == 0) return 0.0;
    const double theta = 2 * std::atan((1 - std::sqrt(1 + 8 * r * r)) / (4 * r));
    return theta * 180 / std::numbers::pi;
}

}  // namespace peridyn
