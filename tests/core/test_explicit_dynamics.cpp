// The explicit driver (velocity Verlet): energy conservation without damage,
// the elastic wave speed of a long bar, and the time-step stability bound.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "bar_specimen.hpp"
#include "case_builder.hpp"
#include "peridyn/simulation.hpp"
#include "simulation_impl.hpp"

namespace peridyn {
namespace {

using test::json;

constexpr double kH = 1e-3;

struct EnergyHistory {
    double worst = 0;        // max |E(t) / E0 - 1|
    double drift = 0;        // (mean over the last 10% - mean over the first 10%) / E0
    double strain_peak = 0;  // max strain energy / E0
    double dt = 0;
    int steps = 0;
};

// A free 8 x 8 x 8 block set in motion by a smooth velocity field (expansion plus
// shear and spin, up to ~1 m/s), bonds unbreakable, for 0.2 ms (about a dozen
// periods of its lowest modes), energies sampled every 5 steps.
EnergyHistory run_free_block(double safety_factor) {
    auto doc = test::box_case(8, 8, 8, kH, 100000);
    const double g = 150;  // 1/s
    doc["solver"]["safety_factor"] = safety_factor;
    doc["initial_velocity"] = {
        {"type", "linear"},
        {"origin", {4 * kH, 4 * kH, 4 * kH}},
        {"value", {0.0, 0.0, 0.0}},
        {"gradient", {{g, 0.5 * g, 0.0}, {0.0, -0.5 * g, 0.0}, {0.3 * g, 0.0, g}}}};
    const Case cs = test::load_valid(doc);
    detail::SimulationState st(cs, RunOptions{1});
    st.compute_forces();
    st.begin_stage(cs.stages[0]);
    const double E0 = st.energies().kinetic_J;
    EnergyHistory h;
    h.dt = st.dt;
    h.steps = int(std::ceil(2e-4 / st.dt));
    std::vector<double> total;
    for (int n = 1; n <= h.steps; ++n) {
        st.velocity_verlet_step();
        if (n % 5) continue;
        const auto e = st.energies();
        total.push_back((e.kinetic_J + e.strain_J) / E0);
        h.worst = std::max(h.worst, std::fabs(total.back() - 1));
        h.strain_peak = std::max(h.strain_peak, e.strain_J / E0);
    }
    const std::size_t w = total.size() / 10;
    double first = 0, last = 0;
    for (std::size_t k = 0; k < w; ++k)
        first += total[k] / w, last += total[total.size() - 1 - k] / w;
    h.drift = last - first;
    std::printf(
        "velocity Verlet, dt = %.3g s (%.3f x bound), %d steps: max |E/E0 - 1| = %.3g, drift %.3g, "
        "peak strain energy %.2f E0\n",
        h.dt, h.dt / st.stable_dt, h.steps, h.worst, h.drift, h.strain_peak);
    return h;
}

TEST(ExplicitDynamics, UndamagedRunConservesEnergy) {
    const auto coarse = run_free_block(0.5);
    const auto fine = run_free_block(0.25);
    EXPECT_GT(coarse.strain_peak, 0.1) << "the block must actually deform";
    // Velocity Verlet is symplectic and second order: the energy error is bounded
    // (no secular drift) and scales as dt^2. At half the stability bound the free
    // surfaces excite modes with omega dt near 1, so the bounded error is a few
    // 1e-3: 1e-2 at 0.5 x bound; halving dt must cut it by 4 (3 to 5 allowed for
    // the sampling of the oscillation); drift below a tenth of the oscillation.
    EXPECT_LT(coarse.worst, 1e-2);
    const double order = coarse.worst / fine.worst;
    std::printf("energy error ratio for dt halved: %.2f (second order: 4)\n", order);
    EXPECT_GT(order, 3.0);
    EXPECT_LT(order, 5.0);
    EXPECT_LT(std::fabs(coarse.drift), 0.1 * coarse.worst);
    EXPECT_LT(std::fabs(fine.drift), 0.1 * fine.worst);
}

// Free-free bar, v_x = g (x - L/2) at t = 0: the odd modes are excited, and in a
// non-dispersive bar every odd mode's end displacement returns to zero at
// t = L / c together, so the first zero crossing of the end's displacement gives c.
double measure_bar_wave_speed(bool surface_correction, double* E_ratio) {
    const int n = 240, w = 5;
    const double L = n * kH;
    auto doc = test::box_case(n, w, w, kH, 1200);
    doc["discretization"]["surface_correction"] = surface_correction ? "energy" : "none";
    doc["initial_velocity"] = {{"type", "linear"},
                               {"origin", {0.5 * L, 0.0, 0.0}},
                               {"value", {0.0, 0.0, 0.0}},
                               {"gradient", {{1.0, 0.0, 0.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 0.0}}}};
    doc["regions"] = {
        {"right_end",
         {{"type", "box"}, {"min", {L - 2 * kH, -1.0, -1.0}}, {"max", {1.0, 1.0, 1.0}}}}};
    doc["outputs"] = {
        {"observables",
         json::array({{{"name", "end"},
                       {"force", {{"region", "right_end"}, {"component", "x"}}},
                       {"displacement", {{"region", "right_end"}, {"component", "x"}}}}})},
        {"curve_every", 1}};
    const Case cs = test::load_valid(doc);
    Simulation sim(cs, RunOptions{1});
    RunObserver quiet;
    const auto summary = sim.run(quiet);
    EXPECT_EQ(summary.status, RunSummary::Status::succeeded) << summary.error;
    const auto& curve = sim.curve();
    double t_zero = -1;
    bool opened = false;
    for (std::size_t k = 1; k < curve.size(); ++k) {
        const double u0 = curve[k - 1].displacement_m[0], u1 = curve[k].displacement_m[0];
        if (u1 > 0) opened = true;
        if (opened && u0 > 0 && u1 <= 0) {
            t_zero = curve[k - 1].time_s + (curve[k].time_s - curve[k - 1].time_s) * u0 / (u0 - u1);
            break;
        }
    }
    EXPECT_GT(t_zero, 0) << "the end did not swing back within the run";
    const double c = L / t_zero, c_bar = std::sqrt(cs.material.E / cs.material.density);
    *E_ratio = c * c / (c_bar * c_bar);
    std::printf(
        "bar %dh x %dh x %dh, surface correction %s: c = %.1f m/s, sqrt(E/rho) = %.1f m/s, "
        "c/c_bar = %.4f, rho c^2 / E = %.4f (%lld steps of %.3g s)\n",
        n, w, w, surface_correction ? "energy" : "none", c, c_bar, c / c_bar, *E_ratio,
        (long long)summary.steps, summary.dt);
    return c / c_bar;
}

// The long-wave speed of a bar is sqrt(E_eff / rho) with E_eff its static modulus:
// compared here with the modulus ADR finds for a 36h bar of the same 5h x 5h
// section, and with sqrt(E / rho). End effects (a horizon at each end of a 240h
// bar) and the dispersion of the fundamental (wavelength 480h = 160 delta) are
// each well under 0.5%: 1% on rho c^2 / E_static.
TEST(ExplicitDynamics, WaveSpeedInALongBarWithSurfaceCorrection) {
    double E_ratio = 0;
    const double ratio = measure_bar_wave_speed(true, &E_ratio);
    const auto bar = test::pull_bar(true, 5);
    const double E_static = bar.E_eff / test::kFoamE;
    std::printf("dynamic rho c^2 / E = %.4f, static E_eff / E of the same section = %.4f\n",
                E_ratio, E_static);
    EXPECT_NEAR(E_ratio / E_static, 1.0, 0.01);
    // Against sqrt(E / rho): the energy correction calibrates uniaxial strain, and a
    // 5h section (< 2 delta) has no particle whose neighbours are all uncorrected, so
    // the bar comes out 6.4% stiff (static) and c 3.1% fast; 4% on c.
    EXPECT_NEAR(ratio, 1.0, 0.04);
}

TEST(ExplicitDynamics, WaveSpeedInALongBarWithoutSurfaceCorrection) {
    double E_ratio = 0;
    const double ratio = measure_bar_wave_speed(false, &E_ratio);
    const auto bar = test::pull_bar(false, 5);
    const double E_static = bar.E_eff / test::kFoamE;
    std::printf("dynamic rho c^2 / E = %.4f, static E_eff / E of the same section = %.4f\n",
                E_ratio, E_static);
    EXPECT_NEAR(E_ratio / E_static, 1.0, 0.01);
    // A 5h x 5h bar with delta = 3h has no particle with a full family, and even a
    // full family is 13.5% soft under uniaxial strain with partial volumes: the bar
    // must be slower than sqrt(0.865 E / rho) = 0.93 c_bar, yet still a bar (not
    // slower than half).
    EXPECT_LT(ratio, 0.93);
    EXPECT_GT(ratio, 0.5);
}

TEST(ExplicitDynamics, StabilityBoundRejectsATimeStepAboveIt) {
    auto doc = test::box_case(8, 8, 8, kH);
    CaseSize size;
    const Case cs = test::load_valid(doc, &size);
    // The bound sqrt(2 rho / sum_j (c / |xi|) w V_j) for a full family, from the
    // lattice: sum_j = c h^2 sum_m w(m) / m. The 8^3 block has a full-family particle.
    double sum = 0;
    test::for_each_lattice_offset(
        3.0, [&](int, int, int, double m) { sum += test::lattice_partial_fraction(m, 3.0) / m; });
    const double bound = std::sqrt(2 * cs.material.density / (micromodulus(cs) * kH * kH * sum));
    std::printf(
        "stability bound: %.6g s (load_case %.6g s); continuum delta sqrt(rho / 12 E) = %.6g s\n",
        bound, size.stable_dt, 3 * kH * std::sqrt(cs.material.density / (12 * cs.material.E)));
    EXPECT_NEAR(size.stable_dt, bound, 1e-6 * bound);  // float weights
    Simulation sim(cs);
    EXPECT_NEAR(sim.stable_dt(), bound, 1e-6 * bound);
    EXPECT_NEAR(sim.dt(), 0.5 * bound, 1e-6 * bound);  // safety_factor 0.5

    doc["solver"]["dt"] = 1.01 * bound;
    auto r = load_case(doc);
    ASSERT_FALSE(r.ok());
    ASSERT_EQ(r.errors.size(), 1u);
    EXPECT_EQ(r.errors[0].path, "/solver/dt");
    EXPECT_NE(r.errors[0].message.find("stability bound"), std::string::npos)
        << r.errors[0].message;

    doc["solver"]["dt"] = 0.99 * bound;
    EXPECT_TRUE(load_case(doc).ok());

    doc["solver"]["dt"] = 1.01 * bound;
    doc["solver"]["on_unstable"] = "warn";
    r = load_case(doc);
    ASSERT_TRUE(r.ok());
    // A run with the over-large step warns instead of refusing.
    struct Collect : RunObserver {
        std::vector<std::string> messages;
        void on_message(const std::string& m) override { messages.push_back(m); }
    } collect;
    Simulation warned(*r.value);
    warned.run(collect);
    ASSERT_FALSE(collect.messages.empty());
    EXPECT_NE(collect.messages[0].find("stability bound"), std::string::npos);
}

}  // namespace
}  // namespace peridyn
