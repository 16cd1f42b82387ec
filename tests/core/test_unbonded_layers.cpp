// Layers farther apart than the horizon (the study's three sheets t/3 apart):
// a valid case with a warning, the layers share no bond, and each layer's
// in-plane response is that of one sheet of particles of volume h*h*t/3.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "case_builder.hpp"
#include "peridyn/simulation.hpp"
#include "simulation_impl.hpp"

namespace peridyn {
namespace {

using test::json;

constexpr double kH = 1e-3, kT = 0.02;

// A 16h x 16h plate of thickness kT in `layers` sheets `pitch` apart.
json plate(int layers, double thickness, double pitch) {
    json doc = test::box_case(16, 16, 1, kH);
    doc["geometry"]["max"] = {16 * kH, 16 * kH, thickness};
    doc["discretization"]["thickness"] = {
        {"mode", "layers"}, {"layers", layers}, {"layer_spacing", pitch}};
    return doc;
}

// Interior in-plane energy density of each particle under a uniaxial stretch eps along x,
// W_i = sum_j (c s^2 |xi| / 4) w V_j over both ends of every bond.
std::vector<double> uniaxial_energy_density(const detail::SimulationState& st, double eps) {
    std::vector<double> x(st.body.reference);
    for (std::int64_t i = 0; i < st.body.size(); ++i) x[3 * i] *= 1 + eps;
    const double c = micromodulus(st.cs);
    std::vector<double> W(st.body.size(), 0.0);
    for (std::int64_t i = 0; i < st.body.size(); ++i)
        st.bonds.for_each_in_row(i, [&](std::int64_t b, std::int32_t j) {
            double r2 = 0;
            for (int k = 0; k < 3; ++k) r2 += std::pow(x[3 * j + k] - x[3 * i + k], 2);
            const double L = st.bonds.length0_of(b);
            const double s = (std::sqrt(r2) - L) / L;
            const double e = 0.25 * c * s * s * L * st.bonds.bond_weight_of(b, i, j);
            W[i] += e * st.body.volume[j];
            W[j] += e * st.body.volume[i];
        });
    return W;
}

bool interior(const detail::SimulationState& st, std::int64_t i, double margin) {
    for (int k = 0; k < 2; ++k) {
        const double p = st.body.reference[3 * i + k];
        if (p <= margin || p >= 16 * kH - margin) return false;
    }
    return true;
}

TEST(UnbondedLayers, AreValidWithAWarningAtTheLayerSpacing) {
    const auto r = load_case(plate(3, kT, kT / 3));
    ASSERT_TRUE(r.ok());
    ASSERT_EQ(r.value->warnings.size(), 1u);
    EXPECT_EQ(r.value->warnings[0].path, "/discretization/thickness/layer_spacing");
    EXPECT_NE(r.value->warnings[0].message.find("share no bond"), std::string::npos);
    // Bonded layers (pitch h, within the horizon 3h): no warning.
    const auto bonded = load_case(plate(3, kT, kH));
    ASSERT_TRUE(bonded.ok());
    EXPECT_TRUE(bonded.value->warnings.empty());
    // A run records the warning in its summary.
    Simulation sim(*r.value, RunOptions{1});
    RunObserver quiet;
    const auto j = sim.run(quiet).to_json();
    ASSERT_EQ(j["warnings"].size(), 1u);
    EXPECT_EQ(j["warnings"][0]["path"], "/discretization/thickness/layer_spacing");
}

TEST(UnbondedLayers, ShareNoBondAndEachRespondsAsOneSheetOfVolumeHHTOver3) {
    const Case cs = test::load_valid(plate(3, kT, kT / 3));
    detail::SimulationState st(cs, RunOptions{1});
    // No bond joins two layers: every bond lies in one plane z = const.
    std::int64_t bonds = 0, across = 0;
    for (std::int64_t i = 0; i < st.body.size(); ++i)
        st.bonds.for_each_in_row(i, [&](std::int64_t, std::int32_t j) {
            ++bonds;
            across +=
                std::fabs(st.body.reference[3 * i + 2] - st.body.reference[3 * j + 2]) > 1e-12;
        });
    EXPECT_EQ(across, 0);
    const Case sheet_case = test::load_valid(plate(1, kT / 3, kH));
    detail::SimulationState sheet(sheet_case, RunOptions{1});
    EXPECT_EQ(bonds, 3 * sheet.bonds.bond_count());
    for (double v : st.body.volume) ASSERT_DOUBLE_EQ(v, kH * kH * kT / 3);

    // Lattice sum for an interior particle of one sheet: in-plane offsets (a, b) with
    // |(a, b)| <= 3, partial-volume fraction w(m), V = h^2 t / 3, exact stretch of each bond
    // under x -> (1 + eps) x:  W = (c / 4) V h sum m w(m) s(a, b)^2.
    const double eps = 1e-4, c = micromodulus(cs), V = kH * kH * kT / 3;
    double sum = 0, sum_cos4 = 0;
    test::for_each_lattice_offset(3.0, [&](int a, int b, int k, double m) {
        if (k != 0) return;
        const double s = std::hypot((1 + eps) * a, double(b)) / m - 1;
        const double w = test::lattice_partial_fraction(m, 3.0);
        sum += m * w * s * s;
        sum_cos4 += m * w * std::pow(a / m, 4);
    });
    const double W_lattice = 0.25 * c * V * kH * sum;
    const auto W = uniaxial_energy_density(st, eps);
    const auto W_sheet = uniaxial_energy_density(sheet, eps);
    const double delta = cs.discretization.horizon;
    int deep = 0;
    double worst = 0, worst_sheet = 0;
    for (std::int64_t i = 0; i < st.body.size(); ++i) {
        if (!interior(st, i, delta)) continue;
        ++deep;
        worst = std::max(worst, std::fabs(W[i] / W_lattice - 1));
    }
    for (std::int64_t i = 0; i < sheet.body.size(); ++i)
        if (interior(sheet, i, delta))
            worst_sheet = std::max(worst_sheet, std::fabs(W_sheet[i] / W_lattice - 1));
    // 16 x 16 sites at cell centres, farther than 3 spacings from each edge: 10 x 10 per layer.
    EXPECT_EQ(deep, 3 * 10 * 10);
    // The in-plane uniaxial modulus of a sheet, 2 W / eps^2 = (c V h / 2) sum m w cos^4, against
    // the continuum estimate of the same sum, 3 E t_l / (2 delta) with t_l = t / 3 (a disc of
    // in-plane neighbours instead of the ball: no Poisson ratio fixed at 1/4 here).
    const double modulus = 0.5 * c * V * kH * sum_cos4;
    std::printf(
        "sheet of volume h*h*t/3: interior W / lattice sum - 1: max %.3g (layers), %.3g (single "
        "sheet); "
        "in-plane modulus %.4g Pa = %.3f E (continuum disc %.3f E)\n",
        worst, worst_sheet, modulus, modulus / cs.material.E, 1.5 * (kT / 3) / delta);
    // Tolerance: the weights are floats (relative 1e-7 each) and the stretch comes from rounded
    // coordinates; 1e-6 relative. Any bond between the layers, or another volume, breaks it.
    EXPECT_LT(worst, 1e-6);
    EXPECT_LT(worst_sheet, 1e-6);
    EXPECT_NEAR(2 * W_lattice / (eps * eps) / modulus, 1.0, 1e-3);  // linear in eps to O(eps)
}

}  // namespace
}  // namespace peridyn
