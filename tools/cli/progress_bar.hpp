// A one-line progress bar on a terminal; plain periodic lines otherwise.
#pragma once

#include <cstdio>
#include <string>

#include "peridyn/run_observer.hpp"

namespace peridyn::cli {

class ProgressBar {
public:
    explicit ProgressBar(std::FILE* out, bool quiet);
    void update(const Progress& p);
    void finish();

private:
    std::FILE* out_;
    bool tty_, quiet_, drawn_ = false;
    double last_plain_ = -1e9;
};

std::string format_duration(double seconds);

}  // namespace peridyn::cli
