// A block of the linear peridynamic solid for the LPS tests: the case, its body and bonds,
// an LpsForce set up on them, and the per-particle energy density from the kernel's theta.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include "bond_family.hpp"
#include "case_builder.hpp"
#include "force/lps_force.hpp"
#include "peridyn/simulation.hpp"
#include "simulation_impl.hpp"

namespace peridyn::test {

struct LpsBlock {
    Case cs;
    detail::Body body;
    detail::BondFamily bonds;
    detail::LpsForce force;
    // `corrected`: set the force up with the case's surface correction, else without one.
    LpsBlock(const json& doc, bool corrected, int threads, detail::LpsForce::Kernel kernel)
        : cs(load_valid(doc)),
          body(detail::build_body(cs)),
          bonds(detail::build_bond_family(body, cs)),
          force(cs.material.bulk_modulus(), cs.material.shear_modulus(), critical_stretch(cs),
                threads, kernel) {
        force.setup(bonds, body, corrected && cs.discretization.surface_correction);
    }
    // W_i = K theta_i^2 / 2 + (15 G / (2 m_i)) sum_j beta_i omega (e - theta_i |xi| / 3)^2 w V_j
    // with theta from the kernel (beta = 1 without the correction).
    std::vector<double> energy_density(const std::vector<double>& x) {
        std::vector<double> L(x.size());
        force.compute(bonds, x, body.volume, L, false);
        const auto& theta = force.dilatation();
        const auto& m = force.weighted_volume();
        const auto& c = force.surface_correction();
        const double K = force.bulk_modulus(), G = force.shear_modulus();
        std::vector<double> W(body.size());
        for (std::int64_t i = 0; i < body.size(); ++i) W[i] = 0.5 * K * theta[i] * theta[i];
        for (std::int64_t i = 0; i < body.size(); ++i)
            bonds.for_each_in_row(i, [&](std::int64_t b, std::int32_t j32) {
                const std::int64_t j = j32;
                const auto& k = bonds.class_of(b);
                double r2 = 0;
                for (int a = 0; a < 3; ++a) r2 += std::pow(x[3 * j + a] - x[3 * i + a], 2);
                const double e = std::sqrt(r2) - k.length0;
                const double ei = e - theta[i] * k.length0 / 3, ej = e - theta[j] * k.length0 / 3;
                const double bi = c.empty() ? 1.0 : c.beta(i, k.n2);
                const double bj = c.empty() ? 1.0 : c.beta(j, k.n2);
                W[i] += 7.5 * G / m[i] * bi * k.influence * ei * ei * k.volume_fraction * body.volume[j];
                W[j] += 7.5 * G / m[j] * bj * k.influence * ej * ej * k.volume_fraction * body.volume[i];
            });
        return W;
    }
};

}  // namespace peridyn::test
