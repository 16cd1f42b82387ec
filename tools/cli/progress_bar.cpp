#include "progress_bar.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>

namespace peridyn::cli {

std::string format_duration(double s) {
    if (s < 0 || !std::isfinite(s)) return "--:--";
    const long t = std::lround(s);
    char buf[32];
    if (t >= 3600) std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
    else std::snprintf(buf, sizeof buf, "%02ld:%02ld", t / 60, t % 60);
    return buf;
}

ProgressBar::ProgressBar(std::FILE* out, bool quiet) : out_(out), tty_(isatty(fileno(out))), quiet_(quiet) {}

void ProgressBar::update(const Progress& p) {
    if (quiet_) return;
    const int width = 30;
    const int filled = static_cast<int>(std::lround(std::clamp(p.fraction, 0.0, 1.0) * width));
    if (tty_) {
        std::string bar(filled, '#');
        bar += std::string(width - filled, '-');
        std::fprintf(out_, "\r[%s] %5.1f%%  stage %d/%d %-12.12s step %-9lld F %10.4g N  u %10.4g m  broken %-8lld ETA %s ",
                     bar.c_str(), 100 * p.fraction, p.stage_index + 1, p.stage_count, p.stage_name.c_str(),
                     static_cast<long long>(p.step), p.force_N, p.displacement_m,
                     static_cast<long long>(p.broken_bonds), format_duration(p.eta_s).c_str());
        std::fflush(out_);
        drawn_ = true;
    } else if (p.elapsed_s - last_plain_ >= 5.0 || p.fraction >= 1.0) {
        last_plain_ = p.elapsed_s;
        std::fprintf(out_, "progress %.1f%% stage=%s step=%lld force_N=%.6g displacement_m=%.6g broken=%lld eta=%s\n",
                     100 * p.fraction, p.stage_name.c_str(), static_cast<long long>(p.step), p.force_N,
                     p.displacement_m, static_cast<long long>(p.broken_bonds), format_duration(p.eta_s).c_str());
        std::fflush(out_);
    }
}

void ProgressBar::finish() {
    if (drawn_) std::fputc('\n', out_);
    drawn_ = false;
}

}  // namespace peridyn::cli
