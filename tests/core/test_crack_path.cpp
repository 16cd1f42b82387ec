// The crack-path and mode-mixity measures that `peridyn reproduce` reports,
// on synthetic particle states whose answer is known.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "peridyn/crack_path.hpp"

namespace peridyn {
namespace {

constexpr double kH = 1e-3;

// A lattice of (2 nx) x ny x nz sites at cell centres, x symmetric about 0, y from 0.
ParticleState lattice(int nx, int ny, int nz) {
    ParticleState s;
    for (int k = 0; k < nz; ++k)
        for (int j = 0; j < ny; ++j)
            for (int i = -nx; i < nx; ++i) {
                s.x.push_back((i + 0.5) * kH);
                s.y.push_back((j + 0.5) * kH);
                s.z.push_back((k + 0.5) * kH);
            }
    const std::size_t n = s.x.size();
    s.ux.assign(n, 0.0);
    s.uy.assign(n, 0.0);
    s.uz.assign(n, 0.0);
    s.damage.assign(n, 0.0);
    s.volume.assign(n, kH * kH * kH);
    return s;
}

TEST(CrackPath, AStraightDamagedColumnHasZeroAngleAndAnInclinedOneItsSlope) {
    for (const double angle_deg : {0.0, 20.0, -35.0}) {
        ParticleState s = lattice(30, 60, 2);
        const double y0 = 20 * kH, t = std::tan(angle_deg * std::numbers::pi / 180);
        // Damage the particles within half a spacing of the line x = t (y - y0), above y0.
        for (std::size_t i = 0; i < s.x.size(); ++i)
            if (s.y[i] >= y0 && std::fabs(s.x[i] - t * (s.y[i] - y0)) <= 0.5 * kH + 1e-12)
                s.damage[i] = 0.6;
        const CrackPath p = trace_crack(s, y0, kH, 0.25, 15 * kH);
        ASSERT_GE(p.points.size(), 30u);
        // The centroid of the lattice sites nearest the line is the line to within h/2, so the
        // fitted slope over 15 h is within atan(1/15) ~ 4 degrees of the line's.
        EXPECT_NEAR(p.angle_at_start_deg, angle_deg, 4.0) << angle_deg;
        EXPECT_NEAR(p.top_y_m, 59.5 * kH, 1.5 * kH);
    }
}

TEST(CrackPath, NotchTipMixityIsTheMeanDisplacementJumpAcrossThePlane) {
    ParticleState s = lattice(10, 40, 3);
    const double tip = 20 * kH, opening = 2e-5, sliding = -1.5e-5;
    for (std::size_t i = 0; i < s.x.size(); ++i) {
        const double side = s.x[i] > 0 ? 0.5 : -0.5;
        s.ux[i] = side * opening + 3e-6;  // plus a rigid translation, which must not count
        s.uy[i] = side * sliding - 7e-6;
        if (s.y[i] >= tip) s.ux[i] = s.uy[i] = 0;  // above the tip: no jump
    }
    const NotchTipMixity m = notch_tip_mixity(s, tip, kH, 3 * kH);
    EXPECT_EQ(m.pairs, 3 * 3);  // 3 rows below the tip, 3 planes in z
    EXPECT_NEAR(m.opening_m, opening, 1e-18);
    EXPECT_NEAR(m.sliding_m, sliding, 1e-18);
    EXPECT_NEAR(m.ratio(), -0.75, 1e-12);
}

TEST(CrackPath, MaximumTangentialStressKinkAngle) {
    // Erdogan & Sih: pure mode I goes straight, pure mode II kinks by acos(1/3) = 70.53 deg,
    // K_II = K_I by 2 atan(-1/2) = -53.13 deg; the sign follows -K_II.
    EXPECT_EQ(mts_kink_angle_deg(0.0), 0.0);
    EXPECT_NEAR(mts_kink_angle_deg(1.0), -53.130, 1e-3);
    EXPECT_NEAR(mts_kink_angle_deg(-1.0), 53.130, 1e-3);
    EXPECT_NEAR(mts_kink_angle_deg(1e9), -std::acos(1.0 / 3.0) * 180 / std::numbers::pi, 1e-3);
    // Small mixity: theta ~ -2 r (radians).
    EXPECT_NEAR(mts_kink_angle_deg(1e-4), -2e-4 * 180 / std::numbers::pi, 1e-8);
}

}  // namespace
}  // namespace peridyn
