// Closed-form PMB relations (peridyn/pmb.hpp) and the case's derived constants,
// checked against the continuum integrals they come from.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "case_builder.hpp"
#include "peridyn/case.hpp"
#include "peridyn/pmb.hpp"

namespace peridyn {
namespace {

using test::json;

using std::numbers::pi;

// Composite Simpson rule on [a, b] with n (even) intervals.
template <class F>
double simpson(F&& f, double a, double b, int n) {
    const double h = (b - a) / n;
    double s = f(a) + f(b);
    for (int k = 1; k < n; ++k) s += (k % 2 ? 4.0 : 2.0) * f(a + k * h);
    return s * h / 3.0;
}

constexpr double kE = test::kFoamE;
constexpr double kDelta = 3.75e-3;  // the study's horizon, 3 x 1.25 mm

TEST(PmbFormulas, MicromodulusIs12EOverPiDelta4And18KOverPiDelta4) {
    const double c = pmb::micromodulus(kE, kDelta);
    // Exact algebra: only round-off separates the forms.
    EXPECT_NEAR(c, 12 * kE / (pi * std::pow(kDelta, 4)), 1e-14 * c);
    EXPECT_NEAR(c, 18 * pmb::bulk_modulus(kE) / (pi * std::pow(kDelta, 4)), 1e-14 * c);
    EXPECT_NEAR(pmb::bulk_modulus(kE), kE / (3 * (1 - 2 * 0.25)), 1e-14 * kE);
}

TEST(PmbFormulas, MicromodulusReproducesClassicalEnergyUnderIsotropicStretch) {
    // Continuum PMB energy density under eps_ij = s delta_ij (every bond stretched by s):
    //   W = 1/2 int_H (c s^2 |xi| / 2) dV = int_0^delta pi c s^2 r^3 dr
    // must equal the classical 9/2 K s^2. Simpson is exact for the cubic integrand,
    // so only round-off remains (1e-12).
    const double c = pmb::micromodulus(kE, kDelta), s = 1e-3;
    const double W =
        simpson([&](double r) { return pi * c * s * s * r * r * r; }, 0.0, kDelta, 200);
    const double classical = pmb::classical_energy_density_uniaxial_stretch_all(kE, s);
    EXPECT_NEAR(classical, 4.5 * (2 * kE / 3) * s * s, 1e-14 * classical);
    EXPECT_NEAR(W, classical, 1e-12 * classical)
        << "W = " << W << " J/m^3, classical " << classical;
}

TEST(PmbFormulas, CriticalStretchRules) {
    // Strength rule: s0 = sigma_max / E, the study's 5.36 MPa / 227 MPa.
    const double s0 = pmb::critical_stretch_from_strength(5.36e6, kE);
    EXPECT_NEAR(s0, 5.36e6 / 227e6, 1e-15);
    EXPECT_NEAR(s0, 0.0236123348, 1e-10);
    // Energy rule: s0 = sqrt(5 G0 / (9 K delta)), K = 2E/3.
    const double G0 = 500;
    const double s0e = pmb::critical_stretch_from_energy(G0, kE, kDelta);
    EXPECT_NEAR(s0e * s0e, 5 * G0 / (9 * (2 * kE / 3) * kDelta), 1e-14 * s0e * s0e);
    // The energy rule and G0 = pi c s0^2 delta^5 / 10 are inverses of each other.
    const double c = pmb::micromodulus(kE, kDelta);
    EXPECT_NEAR(pmb::energy_release_rate(c, s0e, kDelta), G0, 1e-12 * G0);
}

TEST(PmbFormulas, FractureEnergyIsTheWorkOfBondsCrossingAPlane) {
    // Silling & Askari (2005): G0 = int_0^delta dz int_z^delta dr int_0^acos(z/r)
    //   (c s0^2 r / 2) 2 pi r^2 sin(phi) dphi  =  pi c s0^2 int_0^delta int_z^delta (r^3 - z r^2)
    //   dr dz.
    // Inner integral: cubic (Simpson exact); outer: quartic in z, 2000 intervals
    // leave a relative error ~1e-13. Tolerance 1e-10.
    const double c = pmb::micromodulus(kE, kDelta), s0 = 0.02;
    auto inner = [&](double z) {
        return simpson([&](double r) { return r * r * r - z * r * r; }, z, kDelta, 20);
    };
    const double G_integral = pi * c * s0 * s0 * simpson(inner, 0.0, kDelta, 2000);
    const double G0 = pmb::energy_release_rate(c, s0, kDelta);
    EXPECT_NEAR(G0, pi * c * s0 * s0 * std::pow(kDelta, 5) / 10, 1e-14 * G0);
    EXPECT_NEAR(G_integral, G0, 1e-10 * G0)
        << "integral " << G_integral << " J/m^2 vs formula " << G0;
}

TEST(PmbFormulas, CaseConstantsFollowTheCaseRules) {
    auto doc = test::box_case(4, 4, 4, 1.25e-3);
    doc["material"]["critical_stretch"] = {{"rule", "strength"}, {"sigma_max", 5.36e6}};
    Case c = test::load_valid(doc);
    EXPECT_NEAR(c.discretization.horizon, kDelta, 1e-15);
    EXPECT_NEAR(micromodulus(c), 12 * kE / (pi * std::pow(kDelta, 4)), 1e-12 * micromodulus(c));
    EXPECT_NEAR(critical_stretch(c), 5.36e6 / kE, 1e-15);
    // The study's s0 and horizon imply G0 = 1.2 E s0^2 delta (printed for the record).
    const double G0 = pmb::energy_release_rate(micromodulus(c), critical_stretch(c), kDelta);
    EXPECT_NEAR(G0, 1.2 * kE * critical_stretch(c) * critical_stretch(c) * kDelta, 1e-12 * G0);
    std::printf("study: s0 = %.6g, c = %.6g N/m^6, implied G0 = %.6g J/m^2\n", critical_stretch(c),
                micromodulus(c), G0);

    doc["material"]["critical_stretch"] = {{"rule", "energy"}, {"G0", 300.0}};
    c = test::load_valid(doc);
    EXPECT_NEAR(critical_stretch(c), std::sqrt(5 * 300.0 / (9 * (2 * kE / 3) * kDelta)), 1e-15);

    doc["material"]["critical_stretch"] = {{"rule", "direct"}, {"s0", 0.0123}};
    c = test::load_valid(doc);
    EXPECT_EQ(critical_stretch(c), 0.0123);

    // An absolute horizon overrides horizon_factor.
    doc["discretization"]["horizon"] = 4e-3;
    c = test::load_valid(doc);
    EXPECT_EQ(c.discretization.horizon, 4e-3);
    EXPECT_NEAR(micromodulus(c), 12 * kE / (pi * std::pow(4e-3, 4)), 1e-12 * micromodulus(c));
}

}  // namespace
}  // namespace peridyn
