// The linear peridynamic solid (LPS; Silling, Epton, Weckner, Xu & Askari 2007,
// J. Elasticity 88), ordinary state-based, in the form LAMMPS's peri/lps uses:
//   m_i     = sum_j omega |xi|^2 w V_j                       (weighted volume, reference family)
//   theta_i = (3 / m_i) sum_j omega |xi| e w V_j,  e = |xi + eta| - |xi|   (dilatation)
//   t_ij    = (3K - 5G) theta_i omega |xi| / m_i + 15 G omega e / m_i
//   L_i     = sum_j (t_ij + t_ji) w V_j (xi + eta) / |xi + eta|
// (t_ij = 3K theta_i omega |xi| / m_i + 15 G omega e^d / m_i with e^d = e - theta_i |xi| / 3.)
// w is the bond's partial-volume fraction, the same in m, theta and L. Bonds
// break by critical stretch as in PMB: in the dilatation pass, so a broken bond
// leaves theta and L in the same step.
// Two passes over the same slots with the same vector kernel: the dilatation
// pass (e and the break test per bond, theta accumulated to both ends), then
// the force pass with per-particle a_i = (3K - 5G) theta_i / m_i and
// b_i = 15 G / m_i, so that t_ij + t_ji = omega (|xi| (a_i + a_j) + (b_i + b_j) e).
#pragma once

#include <cstdint>
#include <vector>

#include "body.hpp"
#include "pmb_force.hpp"

namespace peridyn::detail {

// omega(|xi|) of the case format's choice.
double influence_function(Material::Influence f, double r, double delta);

class LpsForce {
public:
    using Kernel = PmbForce::Kernel;
    LpsForce(double bulk_modulus, double shear_modulus, double critical_stretch, int threads,
             Kernel kernel = Kernel::simd);

    // Splits the groups into slot-balanced blocks (one per thread) and computes the
    // weighted volumes m_i over every bond of the reference family.
    void setup(const BondFamily& bonds, const Body& body);

    // Internal force density L (3 per particle, N/m^3) at `position`, like PmbForce::compute:
    // bonds whose stretch exceeds s0 break first (when breaking); returns how many broke.
    // Deterministic for a given thread count.
    template <class Position, class Volume, class Force>
    std::int64_t compute(BondFamily& bonds, const Position& position, const Volume& volume,
                         Force& force_density, bool breaking = true) {
        return compute_raw(bonds, position.data(), volume.data(),
                           static_cast<std::int64_t>(volume.size()), force_density.data(),
                           breaking);
    }
    std::int64_t compute_raw(BondFamily& bonds, const double* position, const double* volume,
                             std::int64_t n, double* force_density, bool breaking);

    Kernel kernel() const { return kernel_; }
    int threads() const { return threads_; }
    double bulk_modulus() const { return K_; }
    double shear_modulus() const { return G_; }
    const std::vector<double>& weighted_volume() const { return m_; }  // m_i, m^5 omega
    // theta_i of the last compute (empty before).
    const std::vector<double>& dilatation() const { return theta_; }

private:
    double K_, G_, s0_;
    int threads_;
    Kernel kernel_;
    std::vector<double> m_, theta_, volume_;
    std::vector<std::int64_t> group_block_;
    std::vector<BigVector<double>> scratch_;  // per thread: theta sums, then x | y | z forces
    BigVector<double> soa_;                   // positions x | y | z, then a | b per particle
};

// The per-particle stiffness bound S_i of the LPS, the analogue of PMB's
// sum_j (c / |xi|) w V_j (stable step sqrt(2 rho / S_i); ADR's density S_i / 2):
// half the Gerschgorin row sum of the linearised force, direction cosines bounded by 1,
//   S_i = sum_j 15 G omega (1/m_i + 1/m_j) w V_j
//       + |3K - 5G| (A_i D_i / m_i + sum_j omega |xi| w V_j D_j / m_j),
//   A_i = sum_j omega |xi| w V_j,  D_i = 3 A_i / m_i (the sum of |d theta_i / d u|).
// With nu = 1/4 (3K = 5G) it is PMB's sum with c / |xi| = 15 G omega (1/m_i + 1/m_j).
std::vector<double> lps_stiffness_sum(const BondFamily& bonds, const Body& body, double K, double G,
                                      const std::vector<double>& m);

// Strain energy, J: sum_i V_i (K theta_i^2 / 2 + (15 G / (2 m_i)) sum_j omega (e^d)^2 w V_j),
// both directions of each intact bond, at `position`.
double lps_strain_energy(const BondFamily& bonds, const Body& body, double K, double G,
                         const std::vector<double>& m, const std::vector<double>& position);

}  // namespace peridyn::detail
