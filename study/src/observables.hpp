// The quantities the study's tables read from a run's force-displacement curve.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "peridyn/case.hpp"
#include "peridyn/crack_path.hpp"
#include "peridyn/simulation.hpp"
#include "study_values.hpp"

namespace peridyn::study::detail {

// Where the mixed-mode sweep puts the left support, mm (the case's own is -15).
inline constexpr double kSweepLeftSupportMm[] = {-45, -30, -15, -7.5, -3.75};
// A crack's angle at the notch tip is fitted over its first six spacings above
// the tip; a path that stops short of that is too short to have a direction.
inline double crack_fit_length(const Case& c) { return 6 * c.discretization.spacing; }
// How far the traced crack runs above the notch tip (0 with no path).
inline double crack_length(const Case& c, const CrackPath& path) {
    return path.points.empty() ? 0.0 : std::max(0.0, path.top_y_m - c.geometry.notch_length);
}
// The apex travel of the literal variant's time-step check.
inline constexpr double kDtCheckTravelM = 0.00025;

// The through-thickness tearing cases, in the order of the report's tables.
inline const std::vector<std::string> kTearZCases = {"tear-z-dy0", "tear-z-dy1", "tear-z-dy2",
                                                     "tear-z-dy3", "tear-z-confined"};

inline std::size_t observable_index(const Case& c, const std::string& name) {
    for (std::size_t k = 0; k < c.outputs.observables.size(); ++k)
        if (c.outputs.observables[k].name == name) return k;
    throw std::runtime_error("case " + c.name + " has no observable " + name);
}

struct Peak {
    double force_N = 0, displacement_m = 0;
    std::size_t index = 0;
};

// Largest |force| among curve points of stage `stage` (or all, stage < 0).
inline Peak peak_of(const std::vector<CurvePoint>& curve, std::size_t o, int stage) {
    Peak p;
    for (std::size_t k = 0; k < curve.size(); ++k) {
        if (stage >= 0 && curve[k].stage_index != stage) continue;
        if (std::fabs(curve[k].force_N[o]) > std::fabs(p.force_N)) {
            p.force_N = curve[k].force_N[o];
            p.displacement_m = curve[k].displacement_m[o];
            p.index = k;
        }
    }
    return p;
}

// Table 1's quantities of one in-plane tearing run: Delta_x at the end of the
// pre-bend stage and the tearing stage's peak of F_x.
struct TearXRow {
    double dx_stage1_m = 0;
    Peak peak;
    double fx_first_N = 0;  // |F_x| at the tearing stage's first curve point: the drive's jolt
};
inline TearXRow tear_x_row(const Case& c, const std::vector<CurvePoint>& curve) {
    const std::size_t o = observable_index(c, "right_support_Fx");
    TearXRow row;
    const int tear_stage = int(c.stages.size()) - 1;
    for (const auto& p : curve)
        if (p.stage_index == tear_stage - 1) row.dx_stage1_m = p.displacement_m[o];
    row.peak = peak_of(curve, o, tear_stage);
    for (const auto& p : curve)
        if (p.stage_index == tear_stage) {
            row.fx_first_N = std::fabs(p.force_N[o]);
            break;
        }
    return row;
}

// Linear interpolation of |force| at |displacement| = target within a stage; NaN if not reached.
inline double force_at(const std::vector<CurvePoint>& curve, std::size_t o, int stage,
                       double target) {
    for (std::size_t k = 1; k < curve.size(); ++k) {
        if (curve[k].stage_index != stage || curve[k - 1].stage_index != stage) continue;
        const double a = std::fabs(curve[k - 1].displacement_m[o]),
                     b = std::fabs(curve[k].displacement_m[o]);
        if ((a - target) * (b - target) <= 0 && a != b) {
            const double t = (target - a) / (b - a);
            return std::fabs(curve[k - 1].force_N[o]) * (1 - t) +
                   std::fabs(curve[k].force_N[o]) * t;
        }
    }
    return std::nan("");
}

// The through-thickness tearing quantities of one run: the tearing stage's
// peak of F_z, F_z at Delta_z = 20 mm, and the three zones from the damage
// history: no crack until the first bond broken in the tearing stage, crack
// propagation until the supports are no longer joined by any chain of intact
// bonds (the stage's end_on_separation), complete separation after that. A run
// that does not separate reaches the stage's end (Delta_z = 120 mm): then
// separation_m is that end and `separated` is false.
struct TearZRow {
    Peak peak;
    double fz_at_20mm_N = 0, no_crack_until_m = 0, separation_m = 0;
    bool separated = false;
};
inline TearZRow tear_z_row(const Case& c, const std::vector<CurvePoint>& curve,
                           const RunSummary& summary) {
    TearZRow row;
    const auto o = observable_index(c, "right_support_Fz");
    const int tear_stage = int(c.stages.size()) - 1;
    row.peak = peak_of(curve, o, tear_stage);
    row.fz_at_20mm_N = force_at(curve, o, tear_stage, 0.020);
    std::int64_t broken_at_start = -1;
    double first_break = std::nan(""), end = 0;
    for (std::size_t k = 0; k < curve.size(); ++k) {
        const auto& q = curve[k];
        if (q.stage_index != tear_stage) continue;
        if (broken_at_start < 0) broken_at_start = k > 0 ? curve[k - 1].broken_bonds : 0;
        if (std::isnan(first_break) && q.broken_bonds > broken_at_start)
            first_break = std::fabs(q.displacement_m[o]);
        end = std::fabs(q.displacement_m[o]);
    }
    const auto& sep = summary.separated_stages;
    row.separated = std::find(sep.begin(), sep.end(), tear_stage) != sep.end();
    row.no_crack_until_m = std::isnan(first_break) ? end : first_break;
    row.separation_m = end;
    return row;
}

}  // namespace peridyn::study::detail
