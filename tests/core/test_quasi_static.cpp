// Quasi-static loading by adaptive dynamic relaxation (adr.cpp): a bar under
// slow uniaxial tension, its effective modulus, and the relaxation itself.
#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "bar_specimen.hpp"
#include "case_builder.hpp"
#include "peridyn/simulation.hpp"

namespace peridyn {
namespace {

using test::json;

TEST(QuasiStatic, BarModulusWithEnergySurfaceCorrectionIsE) {
    const auto r = test::pull_bar(true);
    // model.md: with the energy correction the bar's modulus must come within 2% of E.
    EXPECT_NEAR(r.E_eff / test::kFoamE, 1.0, 0.02);
}

TEST(QuasiStatic, BarModulusWithoutSurfaceCorrectionIsSofter) {
    const auto r = test::pull_bar(false);
    // Without correction two effects soften the bar: the partial-volume family of a
    // bulk particle stores 0.865 of the classical uniaxial-strain energy at delta = 3h
    // (lattice quadrature), and particles within delta of the four free faces miss
    // part of their family. So E_eff < 0.865 E. The lower bound: no fibre of the
    // cross-section is softer than a corner-edge particle, whose family is about a
    // quarter of the bulk one, so E_eff > 0.865 E / 4; 0.3 E is that with margin.
    EXPECT_LT(r.E_eff / test::kFoamE, 0.865);
    EXPECT_GT(r.E_eff / test::kFoamE, 0.3);
}

TEST(QuasiStatic, AdrConvergesAndTheElasticResponseIsLinear) {
    const auto r = test::pull_bar(false, 5, 1e-6);
    ASSERT_EQ(r.force.size(), 4u);
    EXPECT_TRUE(r.messages.empty()) << r.messages.front();
    for (auto k : r.iterations) EXPECT_LT(k, 50000) << "an increment did not relax";
    // Small strain (2e-4) and a linear bond law: F_k / (k F_1) = 1 up to geometric
    // nonlinearity O(strain) and the relaxation residual (1e-6 of the reaction, and
    // the error in displacement it leaves is at most the condition number times that).
    for (std::size_t k = 0; k < r.force.size(); ++k) {
        EXPECT_NEAR(r.displacement[k], 2e-6 * double(k + 1), 1e-12);
        std::printf("increment %zu: F_k / (k F_1) - 1 = %.3g\n", k + 1,
                    r.force[k] / (double(k + 1) * r.force[0]) - 1);
        EXPECT_NEAR(r.force[k] / (double(k + 1) * r.force[0]), 1.0, 1e-3) << "increment " << k + 1;
    }
}

// model.md: curves are reported against the imposed displacement, so in the
// quasi-static limit they do not depend on the loading rate. The 5h bar pulled by
// explicit dynamics (0.01 m/s x rate_scale 1 and 0.5, mass-proportional damping
// gamma = 1.2e5 1/s, about critical for its fundamental) against ADR. The damping
// drags the bar: for a grip ramp u = v t over a free length L, the quasi-static
// profile gains u_c'' = rho gamma v x / (E L), which stiffens the measured F/u by
// rho gamma L^2 / (3 E t_load), linear in the rate. So: the offset from ADR must
// halve with the rate, match that formula (10%: the grips' edges make L uncertain
// by about one spacing of 30), and vanish when extrapolated to zero rate (0.5%).
TEST(QuasiStatic, ExplicitAtLowRateMatchesAdr) {
    const auto adr = test::pull_bar(false, 5);
    const double k_adr = adr.force.back() / adr.displacement.back();
    std::vector<double> offset;
    for (double rate_scale : {1.0, 0.5}) {
        const double h = test::kBarSpacing;
        auto doc = test::bar_document(5);
        doc["stages"] = json::array(
            {{{"name", "pull"},
              {"drives", json::array({{{"region", "left"}, {"component", "x"}, {"mode", "hold"}},
                                      {{"region", "right"},
                                       {"component", "x"},
                                       {"mode", "velocity"},
                                       {"velocity", 0.01}}})},
              {"end",
               {{"type", "displacement"},
                {"region", "right"},
                {"component", "x"},
                {"value", 8e-6}}},
              {"max_steps", 100000}}});
        doc["solver"] = {{"type", "explicit"},
                         {"safety_factor", 0.8},
                         {"rate_scale", rate_scale},
                         {"damping", 1.2e5}};
        doc["outputs"]["curve_every"] = 100;
        const Case cs = test::load_valid(doc);
        Simulation sim(cs, RunOptions{1});
        RunObserver quiet;
        const auto summary = sim.run(quiet);
        ASSERT_EQ(summary.status, RunSummary::Status::succeeded) << summary.error;
        const auto& end = sim.curve().back();
        const double k = end.force_N[0] / end.displacement_m[0];
        std::printf(
            "explicit, rate_scale %.1f (%lld steps): F/u = %.6g N/m; ADR F/u = %.6g N/m; ratio "
            "%.5f\n",
            rate_scale, (long long)summary.steps, k, k_adr, k / k_adr);
        offset.push_back(k / k_adr - 1);
        const double t_load = 8e-6 / (0.01 * rate_scale), L_free = (test::kBarLength - 6) * h;
        const double predicted =
            cs.material.density * 1.2e5 * L_free * L_free / (3 * adr.E_eff * t_load);
        std::printf("  offset %.4f, damping drag predicts %.4f\n", offset.back(), predicted);
        EXPECT_NEAR(offset.back() / predicted, 1.0, 0.1);
    }
    EXPECT_NEAR(offset[1] / offset[0], 0.5, 0.05) << "the rate effect must be linear in the rate";
    const double extrapolated = 2 * offset[1] - offset[0];  // Richardson, to zero rate
    std::printf("explicit F/u extrapolated to zero rate vs ADR: %.3g\n", extrapolated);
    EXPECT_NEAR(extrapolated, 0.0, 0.005);
}

}  // namespace
}  // namespace peridyn
