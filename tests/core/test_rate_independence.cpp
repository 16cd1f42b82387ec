// Quasi-static limit: on a coarse version of the study's mode-I SCB case, the
// explicit solver at two loading-rate scales and adaptive dynamic relaxation
// give the same force-displacement curve up to the peak (curves are reported
// against imposed displacement, so the rate drops out once it is slow enough).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>

#include "case_builder.hpp"
#include "peridyn/simulation.hpp"

namespace peridyn::test {
namespace {

json coarse_mode1(double factor) {
    std::ifstream in(std::string(PERIDYN_PROTO_DIR) + "/cases/scb-mode1.json");
    json doc = json::parse(in);
    auto& d = doc["discretization"];
    d["spacing"] = d["spacing"].get<double>() * factor;
    d["thickness"]["layer_spacing"] = d["thickness"]["layer_spacing"].get<double>() * factor;
    for (auto& [name, r] : doc["regions"].items()) r["radius"] = r["radius"].get<double>() * factor;
    doc["outputs"]["snapshot_every"] = 0;
    doc["outputs"]["curve_every"] = 20;
    return doc;
}

struct Curve {
    std::vector<double> u, f;  // |apex displacement|, |apex force|
    double peak_f = 0, peak_u = 0;
};

Curve run(const json& doc) {
    const Case c = load_valid(doc);
    Simulation sim(c, RunOptions{1, 10.0});
    RunObserver quiet;
    const auto t0 = std::chrono::steady_clock::now();
    const auto summary = sim.run(quiet);
    EXPECT_EQ(summary.status, RunSummary::Status::succeeded) << summary.error;
    std::printf("%s run: %lld steps, %.1f s\n", doc["solver"].value("type", "explicit").c_str(),
                static_cast<long long>(summary.steps),
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    Curve out;
    for (const auto& p : sim.curve()) {
        out.u.push_back(std::fabs(p.displacement_m[0]));
        out.f.push_back(std::fabs(p.force_N[0]));
        if (out.f.back() > out.peak_f) out.peak_f = out.f.back(), out.peak_u = out.u.back();
    }
    return out;
}

double force_at(const Curve& c, double u) {
    for (std::size_t k = 1; k < c.u.size(); ++k)
        if (c.u[k - 1] <= u && u <= c.u[k] && c.u[k] > c.u[k - 1])
            return c.f[k - 1] + (c.f[k] - c.f[k - 1]) * (u - c.u[k - 1]) / (c.u[k] - c.u[k - 1]);
    return std::nan("");
}

TEST(RateIndependence, ExplicitAtTwoRatesAndAdrAgreeUpToThePeak) {
    // 4x the study's spacing (5 mm): about 1,200 particles, same layers, grips of 2.5 spacings.
    json doc = coarse_mode1(4.0);
    // 3 mm: past the peak (at 1.9 mm, asserted below). ADR follows the quasi-static path one
    // increment at a time, so its curve up to 3 mm is that of a longer run.
    constexpr double travel = 0.003;
    doc["stages"][0]["end"]["value"] = -travel;

    json adr = doc;
    adr["solver"] = {
        {"type", "adr"}, {"increment", 5e-5}, {"tolerance", 1e-5}, {"max_iterations", 100000}};
    const Curve qs = run(adr);
    ASSERT_GT(qs.peak_f, 0);
    ASSERT_LT(qs.peak_u, 0.98 * travel)
        << "the ADR curve must pass its peak within the imposed " << 1e3 * travel << " mm";
    std::printf("ADR: peak %.1f N at %.3f mm\n", qs.peak_f, 1e3 * qs.peak_u);

    // The explicit runs stop at 1.5 times the ADR's peak displacement instead of 6 mm: the curves
    // are compared up to that peak, and each explicit run must pass its own peak before its end
    // (asserted below), so the crack's run to the apex after it is not needed.
    const double ex_travel = std::min(travel, 1.5 * qs.peak_u);
    for (double rate_scale : {375.0, 750.0}) {
        json ex = doc;
        ex["solver"]["rate_scale"] = rate_scale;
        ex["stages"][0]["end"]["value"] = -ex_travel;
        const Curve dyn = run(ex);
        ASSERT_LT(dyn.peak_u, 0.98 * ex_travel)
            << "rate_scale " << rate_scale << ": the explicit curve must pass its peak within "
            << 1e3 * ex_travel << " mm";
        // Compare from a quarter of the peak displacement to the peak: below that the
        // force is small and the start-up transient of the explicit run dominates.
        double worst = 0;
        for (double s = 0.25; s <= 1.0001; s += 0.05) {
            const double u = s * qs.peak_u;
            const double fq = force_at(qs, u), fd = force_at(dyn, u);
            ASSERT_TRUE(std::isfinite(fq) && std::isfinite(fd)) << "u = " << u;
            worst = std::max(worst, std::fabs(fd - fq) / qs.peak_f);
        }
        const double peak_diff = std::fabs(dyn.peak_f - qs.peak_f) / qs.peak_f;
        RecordProperty("rate_scale_" + std::to_string(int(rate_scale)) + "_worst_rel",
                       std::to_string(worst));
        std::printf(
            "rate_scale %.0f: worst |F_explicit - F_adr| / F_peak = %.4f, peak %.1f N at %.3f mm "
            "vs ADR %.1f N (%.2f%%)\n",
            rate_scale, worst, dyn.peak_f, 1e3 * dyn.peak_u, qs.peak_f, 100 * peak_diff);
        // The criterion: the same curve within 5% up to the peak.
        EXPECT_LT(worst, 0.05) << "rate_scale " << rate_scale;
        EXPECT_LT(peak_diff, 0.05) << "rate_scale " << rate_scale;
    }
}

}  // namespace
}  // namespace peridyn::test
