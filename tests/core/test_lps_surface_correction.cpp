// The surface correction of the linear peridynamic solid (lps_force.hpp, docs/model.md):
// every particle of a block and of the study's three-layer plate gives the classical
// dilatation and energy density under the six calibration strains; the corrected force
// is the gradient of the corrected energy; a bar's Young's modulus and Poisson's ratio
// come closer to the given ones; momentum, the stable step, the vector kernel and the
// thread count behave as without the correction.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "bond_family.hpp"
#include "case_builder.hpp"
#include "lps_block.hpp"
#include "force/lps_force.hpp"
#include "peridyn/simulation.hpp"
#include "simulation_impl.hpp"

namespace peridyn {
namespace {

using test::json;

using detail::Body;
using detail::BondFamily;
using detail::LpsForce;

constexpr double kH = 1e-3;

json lps_box(int nx, int ny, int nz, double nu, bool corrected, std::int64_t steps = 1) {
    json doc = test::box_case(nx, ny, nz, kH, steps);
    doc["material"]["model"] = "lps";
    doc["material"]["nu"] = nu;
    doc["discretization"]["surface_correction"] = corrected ? "energy" : "none";
    return doc;
}

// The study's thickness treatment: 3 bonded layers h apart, volume h*h*t/3.
json lps_plate(int nx, int ny, double nu, bool corrected) {
    json doc = lps_box(nx, ny, 2, nu, corrected);
    doc["discretization"]["thickness"] = {{"mode", "layers"}, {"layers", 3}, {"layer_spacing", kH}};
    doc["geometry"]["max"][2] = 20 * kH;  // the thickness t the three layers stand for
    return doc;
}

struct Block : test::LpsBlock {
    explicit Block(const json& doc, int threads = 1,
                   LpsForce::Kernel kernel = LpsForce::Kernel::simd)
        : LpsBlock(doc, true, threads, kernel) {}
    std::vector<double> deformed(const double grad[3][3]) const {
        std::vector<double> x(body.reference);
        for (std::int64_t i = 0; i < body.size(); ++i)
            for (int a = 0; a < 3; ++a)
                for (int b = 0; b < 3; ++b) x[3 * i + a] += grad[a][b] * body.reference[3 * i + b];
        return x;
    }
};

// The six calibration strains at amplitude s: uniaxial along x, y, z, then the engineering
// shears yz, zx, xy; their classical dilatation and energy density.
struct CalibrationState {
    const char* name;
    double grad[3][3];
    double theta, W;
};
std::vector<CalibrationState> calibration_states(double s, double K, double G) {
    std::vector<CalibrationState> v;
    const char* names[6] = {"uniaxial x", "uniaxial y", "uniaxial z",
                            "shear yz",   "shear zx",   "shear xy"};
    const int axes[3][2] = {{1, 2}, {2, 0}, {0, 1}};
    for (int a = 0; a < 6; ++a) {
        CalibrationState c{names[a], {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}}, 0, 0};
        if (a < 3) {
            c.grad[a][a] = s;
            c.theta = s;
            c.W = (0.5 * K + 2 * G / 3) * s * s;
        } else {
            c.grad[axes[a - 3][0]][axes[a - 3][1]] = s / 2;
            c.grad[axes[a - 3][1]][axes[a - 3][0]] = s / 2;
            c.W = 0.5 * G * s * s;
        }
        v.push_back(c);
    }
    return v;
}

// Every particle (faces, edges, corners, interior) of a block, and of the study's plate:
// under uniaxial strain theta = eps, and under all six states W = the classical density,
// to 1e-4 (measured: a few 1e-6, the e = r - |xi| round-off and second-order terms at
// s = 1e-5); without the correction the same particles are off by tens of per cent.
void check_calibration_states(const json& corrected_doc, const json& plain_doc, const char* what) {
    Block blk(corrected_doc), plain(plain_doc);
    ASSERT_FALSE(blk.force.surface_correction().empty());
    EXPECT_EQ(blk.force.surface_correction().uncorrected, 0) << what;
    const double K = blk.cs.material.bulk_modulus(), G = blk.cs.material.shear_modulus();
    const double s = 1e-5;
    for (const auto& st : calibration_states(s, K, G)) {
        const auto x = blk.deformed(st.grad);
        const auto W = blk.energy_density(x);
        const auto W0 = plain.energy_density(x);
        double worst_W = 0, worst_theta = 0, worst_plain = 0, worst_plain_theta = 0;
        for (std::int64_t i = 0; i < blk.body.size(); ++i) {
            worst_W = std::max(worst_W, std::fabs(W[i] / st.W - 1));
            worst_plain = std::max(worst_plain, std::fabs(W0[i] / st.W - 1));
            if (st.theta != 0) {
                worst_theta =
                    std::max(worst_theta, std::fabs(blk.force.dilatation()[i] / st.theta - 1));
                worst_plain_theta = std::max(worst_plain_theta,
                                             std::fabs(plain.force.dilatation()[i] / st.theta - 1));
            }
        }
        std::printf("%s, %-10s: max |W / W_classical - 1| = %.2e corrected, %.3f uncorrected", what,
                    st.name, worst_W, worst_plain);
        if (st.theta != 0)
            std::printf("; max |theta / eps - 1| = %.2e corrected, %.3f uncorrected", worst_theta,
                        worst_plain_theta);
        std::printf("\n");
        EXPECT_LT(worst_W, 1e-4) << what << " " << st.name;
        if (st.theta != 0) {
            EXPECT_LT(worst_theta, 1e-4) << what << " " << st.name;
        }
        EXPECT_GT(worst_plain, 0.05) << what << " " << st.name << ": nothing to correct?";
    }
}

TEST(LpsSurfaceCorrection, BlockParticlesGiveTheClassicalDilatationAndEnergyDensity) {
    check_calibration_states(lps_box(10, 9, 8, 0.3, true), lps_box(10, 9, 8, 0.3, false), "block");
}

TEST(LpsSurfaceCorrection, ThreeLayerPlateGivesTheClassicalDilatationAndEnergyDensity) {
    check_calibration_states(lps_plate(12, 11, 0.3, true), lps_plate(12, 11, 0.3, false), "plate");
}

// The force is the gradient of the corrected energy (lps_strain_energy with the factors):
// central differences of the total energy at a random small deformation of a block, at
// particles of the faces, edges, corners and interior.
TEST(LpsSurfaceCorrection, ForceIsTheGradientOfTheCorrectedEnergy) {
    Block blk(lps_box(8, 7, 6, 0.45, true));
    const auto& c = blk.force.surface_correction();
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(-1, 1);
    std::vector<double> x(blk.body.reference);
    for (double& v : x) v += 1e-4 * kH * u(rng);
    std::vector<double> L(x.size());
    blk.force.compute(blk.bonds, x, blk.body.volume, L, false);
    const double K = blk.force.bulk_modulus(), G = blk.force.shear_modulus();
    const auto& m = blk.force.weighted_volume();
    double worst = 0, scale = 0;
    for (double v : L) scale = std::max(scale, std::fabs(v));
    const double d = 1e-3 * 1e-4 * kH;
    for (std::int64_t i = 0; i < blk.body.size(); i += 7)
        for (int a = 0; a < 3; ++a) {
            std::vector<double> xp(x), xm(x);
            xp[3 * i + a] += d, xm[3 * i + a] -= d;
            const double Ep = detail::lps_strain_energy(blk.bonds, blk.body, K, G, m, xp, &c);
            const double Em = detail::lps_strain_energy(blk.bonds, blk.body, K, G, m, xm, &c);
            const double fd = -(Ep - Em) / (2 * d) / blk.body.volume[i];
            worst = std::max(worst, std::fabs(fd - L[3 * i + a]));
        }
    std::printf("max |L - (-dE/dx / V)| / max |L| = %.3g\n", worst / scale);
    EXPECT_LT(worst, 1e-5 * scale);
}

// Interior particles keep their dilatation: alpha_i = 1 to round-off where the family is
// complete (cubic symmetry), so theta is the uncorrected one at any deformation.
TEST(LpsSurfaceCorrection, InteriorDilatationIsUnchanged) {
    Block blk(lps_box(14, 14, 14, 0.3, true)), plain(lps_box(14, 14, 14, 0.3, false));
    const auto& c = blk.force.surface_correction();
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> u(-1, 1);
    std::vector<double> x(blk.body.reference);
    for (double& v : x) v += 1e-3 * kH * u(rng);
    std::vector<double> L(x.size());
    blk.force.compute(blk.bonds, x, blk.body.volume, L, false);
    plain.force.compute(plain.bonds, x, plain.body.volume, L, false);
    const double delta = blk.cs.discretization.horizon;
    double worst_A = 0, worst_theta = 0, theta_scale = 0;
    int interior = 0;
    for (std::int64_t i = 0; i < blk.body.size(); ++i) {
        bool inside = true;
        for (int a = 0; a < 3; ++a) {
            const double p = blk.body.reference[3 * i + a];
            inside =
                inside && p > blk.cs.geometry.min[a] + delta && p < blk.cs.geometry.max[a] - delta;
        }
        if (!inside) continue;
        ++interior;
        for (int a = 0; a < 3; ++a) worst_A = std::max(worst_A, std::fabs(c.A[3 * i + a] - 1));
        worst_theta = std::max(worst_theta,
                               std::fabs(blk.force.dilatation()[i] - plain.force.dilatation()[i]));
        theta_scale = std::max(theta_scale, std::fabs(plain.force.dilatation()[i]));
    }
    std::printf("%d interior particles: max |A - 1| = %.3g, max |d theta| / max |theta| = %.3g\n",
                interior, worst_A, worst_theta / theta_scale);
    ASSERT_GT(interior, 100);
    EXPECT_LT(worst_A, 1e-12);
    EXPECT_LT(worst_theta, 1e-11 * theta_scale);
}

// A bar pulled along x with free lateral faces, relaxed by ADR: Young's modulus from the
// grip's reaction over the middle third's strain, Poisson's ratio from its lateral strain.
struct BarResponse {
    double E, nu;
};
BarResponse pull_bar(double nu, bool corrected) {
    const int nx = 30, ny = 9;
    json doc = lps_box(nx, ny, ny, nu, corrected);
    doc["regions"] = {
        {"left", {{"type", "box"}, {"min", {-1.0, -1.0, -1.0}}, {"max", {3 * kH, 1.0, 1.0}}}},
        {"right",
         {{"type", "box"}, {"min", {(nx - 3) * kH, -1.0, -1.0}}, {"max", {1.0, 1.0, 1.0}}}}};
    doc["stages"] = json::array(
        {{{"name", "pull"},
          {"drives", json::array({{{"region", "left"}, {"component", "x"}, {"mode", "hold"}},
                                  {{"region", "right"},
                                   {"component", "x"},
                                   {"mode", "velocity"},
                                   {"velocity", 1.0}}})},
          {"end",
           {{"type", "displacement"}, {"region", "right"}, {"component", "x"}, {"value", 3e-6}}},
          {"max_steps", 10}}});
    doc["solver"] = {{"type", "adr"}, {"increment", 3e-6}, {"tolerance", 1e-7}};
    const Case cs = test::load_valid(doc);
    Simulation sim(cs, RunOptions{2});
    RunObserver quiet;
    const auto summary = sim.run(quiet);
    EXPECT_EQ(summary.status, RunSummary::Status::succeeded) << summary.error;
    const auto st = sim.state();
    double sxx = 0, sxu = 0, sx = 0, su = 0, syy = 0, syv = 0, sy = 0, sv = 0;
    int n = 0;
    for (std::size_t i = 0; i < st.x.size(); ++i) {
        if (st.x[i] < nx * kH / 3 || st.x[i] > 2 * nx * kH / 3) continue;
        sx += st.x[i], su += st.ux[i], sxx += st.x[i] * st.x[i], sxu += st.x[i] * st.ux[i];
        sy += st.y[i], sv += st.uy[i], syy += st.y[i] * st.y[i], syv += st.y[i] * st.uy[i];
        ++n;
    }
    const double exx = (n * sxu - sx * su) / (n * sxx - sx * sx);
    const double eyy = (n * syv - sy * sv) / (n * syy - sy * sy);
    // The reaction: minus the internal force on the right grip at the relaxed positions.
    Block blk(doc);
    std::vector<double> x(blk.body.reference), L(x.size());
    for (std::int64_t i = 0; i < blk.body.size(); ++i) {
        x[3 * i] += st.ux[i], x[3 * i + 1] += st.uy[i], x[3 * i + 2] += st.uz[i];
    }
    blk.force.compute(blk.bonds, x, blk.body.volume, L, false);
    double F = 0;
    for (std::int64_t i = 0; i < blk.body.size(); ++i)
        if (blk.body.reference[3 * i] > (nx - 3) * kH) F -= L[3 * i] * blk.body.volume[i];
    const double area = (ny * kH) * (ny * kH);
    return {F / area / exx, -eyy / exx};
}

TEST(LpsSurfaceCorrection, BarModulusAndContractionComeCloserToTheGivenOnes) {
    const double nu = 0.3;
    const BarResponse plain = pull_bar(nu, false), corrected = pull_bar(nu, true);
    const double E = test::kFoamE;
    std::printf(
        "9h x 9h bar, nu = %.2f: E_eff / E = %.4f uncorrected, %.4f corrected; nu_eff = %.4f "
        "uncorrected, %.4f corrected\n",
        nu, plain.E / E, corrected.E / E, plain.nu, corrected.nu);
    EXPECT_LT(std::fabs(corrected.E / E - 1), std::fabs(plain.E / E - 1));
    EXPECT_LT(std::fabs(corrected.nu - nu), std::fabs(plain.nu - nu));
    EXPECT_NEAR(corrected.E / E, 1.0, 0.03);
    EXPECT_NEAR(corrected.nu, nu, 0.02);
}

// Momentum through fracture, with the correction.
TEST(LpsSurfaceCorrection, MomentumIsConservedThroughFracture) {
    json doc = lps_box(20, 10, 6, 0.3, true, 400);
    doc["material"]["critical_stretch"] = {{"rule", "direct"}, {"s0", 2e-3}};
    doc["precracks"] = json::array({{{"corner", {10 * kH, -kH, -kH}},
                                     {"edge_a", {0.0, 5 * kH, 0.0}},
                                     {"edge_b", {0.0, 0.0, 8 * kH}}}});
    doc["initial_velocity"] = {
        {"type", "linear"},
        {"origin", {10 * kH, 5 * kH, 3 * kH}},
        {"value", {0.3, -0.2, 0.1}},
        {"gradient", {{200.0, 0.0, 0.0}, {0.0, 0.0, 50.0}, {0.0, -50.0, 0.0}}}};
    const Case cs = test::load_valid(doc);
    detail::SimulationState st(cs, RunOptions{2});
    ASSERT_FALSE(dynamic_cast<const LpsForce&>(*st.force).surface_correction().empty());
    auto momenta = [&](double P[3], double M[3]) {
        for (int k = 0; k < 3; ++k) P[k] = M[k] = 0;
        for (std::int64_t i = 0; i < st.body.size(); ++i) {
            const double m = cs.material.density * st.body.volume[i];
            const double* x = &st.position[3 * i];
            const double* v = &st.velocity[3 * i];
            for (int k = 0; k < 3; ++k) P[k] += m * v[k];
            M[0] += m * (x[1] * v[2] - x[2] * v[1]);
            M[1] += m * (x[2] * v[0] - x[0] * v[2]);
            M[2] += m * (x[0] * v[1] - x[1] * v[0]);
        }
    };
    double P0[3], M0[3], P1[3], M1[3];
    st.compute_forces();
    st.begin_stage(cs.stages[0]);
    momenta(P0, M0);
    for (int n = 0; n < 400; ++n) st.velocity_verlet_step();
    momenta(P1, M1);
    double scale_p = 0, scale_m = 0;
    for (std::int64_t i = 0; i < st.body.size(); ++i) {
        const double m = cs.material.density * st.body.volume[i];
        const double v =
            std::hypot(st.velocity[3 * i], st.velocity[3 * i + 1], st.velocity[3 * i + 2]);
        scale_p += m * v;
        scale_m +=
            m * std::hypot(st.position[3 * i], st.position[3 * i + 1], st.position[3 * i + 2]) * v;
    }
    double dp = 0, dm = 0;
    for (int k = 0; k < 3; ++k)
        dp = std::max(dp, std::fabs(P1[k] - P0[k])), dm = std::max(dm, std::fabs(M1[k] - M0[k]));
    std::printf("%lld of %lld bonds broke; |dP| / sum m|v| = %.3g, |dM| / sum m|x||v| = %.3g\n",
                (long long)st.broken_bonds, (long long)st.bonds.bond_count(), dp / scale_p,
                dm / scale_m);
    EXPECT_GT(st.broken_bonds, 100);
    EXPECT_LT(dp, 1e-12 * scale_p);
    EXPECT_LT(dm, 1e-12 * scale_m);
}

// The corrected stiffness bound keeps an explicit run stable: at nu = 0.45 and 0.8 of the
// stable step, kinetic plus strain energy stay bounded and the error falls as dt^2; the
// virial is twice the strain energy.
TEST(LpsSurfaceCorrection, StableStepConservesTheCorrectedEnergy) {
    double drift[2];
    for (int half = 0; half < 2; ++half) {
        json doc = lps_box(10, 9, 8, 0.45, true);
        doc["solver"]["safety_factor"] = half ? 0.4 : 0.8;
        const Case cs = test::load_valid(doc);
        detail::SimulationState st(cs, RunOptions{1});
        const double grad[3][3] = {{1e-4, 3e-5, 0}, {3e-5, -2e-5, 1e-5}, {0, 1e-5, 5e-5}};
        for (std::size_t d = 0; d < st.position.size(); ++d) {
            const std::size_t i = d / 3, a = d % 3;
            double u = 0;
            for (int b = 0; b < 3; ++b) u += grad[a][b] * st.body.reference[3 * i + b];
            st.displacement[d] = u;
            st.position[d] = st.body.reference[d] + u;
        }
        st.compute_forces();
        double virial = 0;
        for (std::size_t d = 0; d < st.position.size(); ++d)
            virial += st.force_density[d] * st.displacement[d] * st.body.volume[d / 3];
        const double strain = st.energies().strain_J;
        EXPECT_NEAR(-virial, 2 * strain, 1e-3 * strain);
        st.begin_stage(cs.stages[0]);
        const int steps = half ? 4000 : 2000;
        double worst = 0;
        for (int n = 0; n < steps; ++n) {
            st.velocity_verlet_step();
            if (n % 20 == 19) {
                const auto e = st.energies();
                worst = std::max(worst, std::fabs(e.strain_J + e.kinetic_J - strain) / strain);
            }
        }
        drift[half] = worst;
        std::printf("dt = %.3g s (stable bound %.3g s): max |dE| / E0 over %d steps = %.3g\n",
                    st.dt, st.stable_dt, steps, worst);
        EXPECT_LT(worst, 0.05);
    }
    EXPECT_LT(drift[1], drift[0] / 3);
}

// The corrected vector kernel against the corrected scalar one, 1 against 2 threads.
TEST(LpsSurfaceCorrection, SimdMatchesScalarAndThreadsAgree) {
    const Case cs = test::load_valid(lps_box(13, 11, 9, 0.3, true));
    const Body body = detail::build_body(cs);
    const BondFamily family = detail::build_bond_family(body, cs);
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> u(-1, 1);
    const double s0 = 3e-3;
    std::vector<double> x(body.reference);
    for (double& v : x) v += s0 * kH * u(rng);
    std::vector<std::vector<double>> L;
    std::vector<BondFamily> bonds;
    std::vector<std::int64_t> broken;
    for (auto kernel : {LpsForce::Kernel::scalar, LpsForce::Kernel::simd})
        for (int threads : {1, 2}) {
            bonds.push_back(family);
            LpsForce f(cs.material.bulk_modulus(), cs.material.shear_modulus(), s0, threads,
                       kernel);
            f.setup(bonds.back(), body, true);
            L.emplace_back(x.size());
            broken.push_back(f.compute(bonds.back(), x, body.volume, L.back()));
            EXPECT_EQ(f.compute(bonds.back(), x, body.volume, L.back()), 0);
        }
    EXPECT_GT(broken[0], 0);
    EXPECT_LT(broken[0], family.bond_count());
    for (std::size_t k = 1; k < L.size(); ++k) {
        EXPECT_EQ(broken[k], broken[0]);
        EXPECT_EQ(bonds[k].intact_bits, bonds[0].intact_bits);
        double diff = 0, scale = 0;
        for (std::size_t d = 0; d < x.size(); ++d) {
            diff = std::max(diff, std::fabs(L[k][d] - L[0][d]));
            scale = std::max(scale, std::fabs(L[0][d]));
        }
        std::printf("variant %zu (kernel %s, %d thread(s)) against scalar, 1 thread: %.3g\n", k,
                    k < 2 ? "scalar" : detail::ForceModel::simd_name(), int(k % 2) + 1, diff / scale);
        EXPECT_LT(diff, 1e-11 * scale);
    }
}

// A fracture run of the notched pull with the correction, on 1 and 2 threads.
TEST(LpsSurfaceCorrection, FractureRunWithOneAndTwoThreadsAgrees) {
    json doc = test::notched_pull_case();
    doc["material"]["model"] = "lps";
    doc["material"]["nu"] = 0.3;
    doc["discretization"]["surface_correction"] = "energy";
    const Case cs = test::load_valid(doc);
    std::vector<RunSummary> summary;
    std::vector<ParticleState> state;
    for (int threads : {1, 2}) {
        Simulation sim(cs, RunOptions{threads});
        RunObserver quiet;
        summary.push_back(sim.run(quiet));
        ASSERT_EQ(summary.back().status, RunSummary::Status::succeeded) << summary.back().error;
        state.push_back(sim.state());
    }
    EXPECT_EQ(summary[0].steps, summary[1].steps);
    EXPECT_EQ(summary[0].broken_bonds, summary[1].broken_bonds);
    EXPECT_GT(summary[0].broken_bonds, 0);
    double du = 0, umax = 0;
    for (std::size_t i = 0; i < state[0].ux.size(); ++i) {
        du = std::max(du, std::fabs(state[0].ux[i] - state[1].ux[i]));
        umax = std::max(umax, std::fabs(state[0].ux[i]));
    }
    std::printf("%lld bonds broke in %lld steps; 1 vs 2 threads: max |du_x| / max |u_x| = %.3g\n",
                (long long)summary[0].broken_bonds, (long long)summary[0].steps, du / umax);
    EXPECT_LT(du, 1e-6 * umax);
}

}  // namespace
}  // namespace peridyn
