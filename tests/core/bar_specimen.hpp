// A bar under slow uniaxial tension by adaptive dynamic relaxation, shared by
// the quasi-static tests and the wave-speed test (which compares the dynamic
// modulus of a bar with the static one of the same section).
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "case_builder.hpp"
#include "peridyn/simulation.hpp"

namespace peridyn::test {

inline constexpr double kBarSpacing = 1e-3;
inline constexpr int kBarLength = 36;

struct BarResult {
    double E_eff = 0;           // Pa
    std::vector<double> force;  // N, per increment
    std::vector<double> displacement;
    std::vector<std::int64_t> iterations;
    std::vector<std::string> messages;
};

// The bar of 36h x width x width (h = 1 mm) with its grips `left` and `right` (3 layers
// at each end) and the observable `pull`: the right grip's force and displacement in x.
// Callers add the stages and the solver.
inline json bar_document(int width) {
    const double L = kBarLength * kBarSpacing;
    auto doc = box_case(kBarLength, width, width, kBarSpacing);
    doc["regions"] = {
        {"left",
         {{"type", "box"}, {"min", {-1.0, -1.0, -1.0}}, {"max", {3 * kBarSpacing, 1.0, 1.0}}}},
        {"right",
         {{"type", "box"}, {"min", {L - 3 * kBarSpacing, -1.0, -1.0}}, {"max", {1.0, 1.0, 1.0}}}}};
    doc["outputs"] = {
        {"observables",
         json::array({{{"name", "pull"},
                       {"force", {{"region", "right"}, {"component", "x"}}},
                       {"displacement", {{"region", "right"}, {"component", "x"}}}}})}};
    return doc;
}

// A 36h x width x width bar (h = 1 mm); 3 layers at each end are grips (x only: the bar may
// contract laterally, so the middle is in uniaxial stress). ADR, 4 increments of
// 2 um at the right grip. E_eff = (F / A) / (du_x/dx), the strain fitted over
// the middle third, away from the grips.
// `solver`: the case's solver block (default: ADR at `tolerance`).
inline BarResult pull_bar(bool surface_correction, int width = 10, double tolerance = 1e-6,
                          const json& solver = json()) {
    const double L = kBarLength * kBarSpacing;
    auto doc = bar_document(width);
    doc["discretization"]["surface_correction"] = surface_correction ? "energy" : "none";
    doc["stages"] = pull_stages(1e-3, {{"type", "steps"}, {"steps", 4}});
    doc["solver"] = solver.is_null() ? json{{"type", "adr"},
                                            {"increment", 2e-6},
                                            {"tolerance", tolerance},
                                            {"max_iterations", 50000}}
                                      : solver;
    const Case cs = load_valid(doc);
    Simulation sim(cs, RunOptions{1});
    struct Collect : RunObserver {
        std::vector<std::string> messages;
        void on_message(const std::string& m) override { messages.push_back(m); }
    } collect;
    const auto summary = sim.run(collect);
    EXPECT_EQ(summary.status, RunSummary::Status::succeeded) << summary.error;
    BarResult r;
    for (const auto& p : sim.curve()) {
        r.force.push_back(p.force_N[0]);
        r.displacement.push_back(p.displacement_m[0]);
    }
    r.iterations = summary.iterations_per_increment;
    r.messages = collect.messages;

    // Least-squares slope of u_x against x over particles with x in [L/3, 2L/3].
    const auto st = sim.state();
    double sx = 0, su = 0, sxx = 0, sxu = 0;
    int n = 0;
    for (std::size_t i = 0; i < st.x.size(); ++i) {
        if (st.x[i] < L / 3 || st.x[i] > 2 * L / 3) continue;
        sx += st.x[i], su += st.ux[i], sxx += st.x[i] * st.x[i], sxu += st.x[i] * st.ux[i];
        ++n;
    }
    const double strain = (n * sxu - sx * su) / (n * sxx - sx * sx);
    const double area = width * width * kBarSpacing * kBarSpacing;
    r.E_eff = r.force.back() / area / strain;
    std::printf(
        "bar %dh x %dh x %dh, surface correction %s: F = %.5g N, strain %.4g, E_eff = %.5g Pa = "
        "%.4f E; "
        "%s iterations per increment:",
        kBarLength, width, width, surface_correction ? "energy" : "none", r.force.back(), strain,
        r.E_eff, r.E_eff / cs.material.E, summary.solver.c_str());
    for (auto k : r.iterations) std::printf(" %lld", (long long)k);
    std::printf("\n");
    return r;
}

}  // namespace peridyn::test
