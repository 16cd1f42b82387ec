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
//
// The surface correction (docs/model.md, "LPS surface correction") scales each
// particle's own bonds by two factors of the bond direction n: alpha_i(n) in its
// dilatation and beta_i(n) in its deviatoric energy,
//   theta_i = (3 / m_i) sum_j alpha_i omega |xi| e w V_j
//   W_i     = K theta_i^2 / 2 + (15 G / (2 m_i)) sum_j beta_i omega (e - theta_i |xi| / 3)^2 w V_j
//   alpha_i(n) = sum_k A_k,i n_k^2,  beta_i(n) = sum_p P_p,i phi_p(n),
//   phi = (n_x^4, n_y^4, n_z^4, n_y^2 n_z^2, n_z^2 n_x^2, n_x^2 n_y^2),
// A_i from theta_i = eps under uniaxial strain eps along x, y and z, P_i from
// W_i = the classical energy density under those three strains and the three
// shears. The force is the energy's derivative, bond by bond:
//   t_ij = omega (|xi| (alpha_i P'_i + beta_i R_i) + beta_i b_i e),
//   P'_i = (3 / m_i) (K theta_i - 5 G Q_i / m_i),  R_i = -5 G theta_i / m_i,  b_i = 15 G / m_i,
//   Q_i  = sum_j beta_i omega |xi| (e - theta_i |xi| / 3) w V_j,
// so the dilatation pass accumulates sum_j phi_p omega |xi| e w V_j (six sums, alpha
// written in the quartic basis with sum_k n_k^2 = 1) and the force pass reads twelve
// per-particle coefficients, sum_p phi_p (U_p,i + U_p,j) and sum_p phi_p (W_p,i + W_p,j).
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "bond_family.hpp"
#include "force/force_model.hpp"

namespace peridyn::detail {

// omega(|xi|) of the case format's choice.
double influence_function(Material::Influence f, double r, double delta);

// The quartic basis phi_p(n) of the deviatoric factor, from the squared direction cosines.
inline void quartic_basis(const double n2[3], double phi[6]) {
    phi[0] = n2[0] * n2[0];
    phi[1] = n2[1] * n2[1];
    phi[2] = n2[2] * n2[2];
    phi[3] = n2[1] * n2[2];
    phi[4] = n2[2] * n2[0];
    phi[5] = n2[0] * n2[1];
}

// The LPS surface correction's per-particle factors (see the top of this file).
struct LpsSurfaceCorrection {
    std::vector<double> A;       // 3 per particle: alpha_i(n) = sum_k A_k,i n_k^2
    std::vector<double> P;       // 6 per particle: beta_i(n) = sum_p P_p,i phi_p(n)
    std::vector<double> m_beta;  // sum_j beta_i omega |xi|^2 w V_j (the reference family)
    // Particles left uncorrected (alpha = beta = 1): a calibration system without a
    // solution (a family in a plane or on a line) or a factor not positive on every bond.
    std::int64_t uncorrected = 0;
    bool empty() const { return A.empty(); }
    double alpha(std::int64_t i, const double n2[3]) const {
        return A[3 * i] * n2[0] + A[3 * i + 1] * n2[1] + A[3 * i + 2] * n2[2];
    }
    double beta(std::int64_t i, const double n2[3]) const {
        double phi[6];
        quartic_basis(n2, phi);
        double b = 0;
        for (int p = 0; p < 6; ++p) b += P[6 * i + p] * phi[p];
        return b;
    }
};

// Calibrates the correction over the reference family (every bond, as m_i): for each
// particle, A from the three uniaxial strains' dilatation, then P from the six states'
// energy density (K, G the moduli, m the weighted volumes).
LpsSurfaceCorrection lps_surface_correction(const BondFamily& bonds, const Body& body, double K,
                                            double G, const std::vector<double>& m);

class LpsForce final : public ForceModel {
public:
    LpsForce(double bulk_modulus, double shear_modulus, double critical_stretch, int threads,
             Kernel kernel = Kernel::simd);

    // Splits the groups into slot-balanced blocks (one per thread) and computes the
    // weighted volumes m_i over every bond of the reference family; with
    // surface_correction, calibrates the correction's factors too (the bond family's
    // classes must then be keyed by direction).
    void setup(const BondFamily& bonds, const Body& body, bool surface_correction = false) override;

    // Internal force density L (ForceModel::compute): bonds whose stretch exceeds s0 break
    // in the dilatation pass (when breaking), so a broken bond leaves theta and L alike.
    std::int64_t compute_raw(BondFamily& bonds, const double* position, const double* volume,
                             std::int64_t n, double* force_density, bool breaking) override;

    // Called once per compute, between the passes, with theta_i summed over the
    // particle's intact bonds (and, with the surface correction, Q_i; empty without
    // it), before the force pass reads them: a domain split can overwrite its ghost
    // particles' entries with their owners' values there. Empty: no call.
    using DilatationExchange =
        std::function<void(std::vector<double>& theta, std::vector<double>& q)>;
    void set_dilatation_exchange(DilatationExchange f) { exchange_ = std::move(f); }

    double bulk_modulus() const { return K_; }
    double shear_modulus() const { return G_; }
    const std::vector<double>& weighted_volume() const { return m_; }  // m_i, m^5 omega
    // theta_i of the last compute (empty before).
    const std::vector<double>& dilatation() const { return theta_; }
    // Empty without the surface correction.
    const LpsSurfaceCorrection& surface_correction() const { return correction_; }

    // The stiffness bound and the strain energy below, with this force's correction.
    std::vector<double> stiffness_sum(const BondFamily& bonds, const Body& body) const override;
    double strain_energy(const BondFamily& bonds, const Body& body,
                         const std::vector<double>& position) const override;
    // lambda_ii >= 1/4 sum_j |K_ij| with the row sum bounded by 2 S_i (direction cosines
    // bounded by 1), the same for the three components.
    std::vector<double> fictitious_density(const BondFamily& bonds,
                                           const Body& body) const override;
    // Not available: theta_i of a ghost needs its owner's family.
    double owned_strain_energy(const BondFamily& bonds, const Body& body,
                               const std::vector<double>& position,
                               const std::function<bool(std::int64_t)>& owns) const override;
    // The dilatation pass, then the force pass.
    int slot_passes() const override { return 2; }

private:
    double K_, G_;
    std::int64_t compute_corrected(BondFamily& bonds, const double* position, std::int64_t n,
                                   double* force_density, bool breaking);
    std::vector<double> m_, theta_, q_, volume_;
    DilatationExchange exchange_;
    LpsSurfaceCorrection correction_;
    std::vector<double> coefficient_;  // corrected: A-hat | P, 12 per particle (quartic basis)
    // scratch_ per thread: theta sums, then x | y | z forces; soa_: positions x | y | z,
    // then a | b per particle.
};

// The per-particle stiffness bound S_i of the LPS, the analogue of PMB's
// sum_j (c / |xi|) w V_j (stable step sqrt(2 rho / S_i); ADR's density S_i / 2):
// half the Gerschgorin row sum of the linearised force, direction cosines bounded by 1,
//   S_i = sum_j 15 G omega (1/m_i + 1/m_j) w V_j
//       + |3K - 5G| (A_i D_i / m_i + sum_j omega |xi| w V_j D_j / m_j),
//   A_i = sum_j omega |xi| w V_j,  D_i = 3 A_i / m_i (the sum of |d theta_i / d u|).
// With nu = 1/4 (3K = 5G) it is PMB's sum with c / |xi| = 15 G omega (1/m_i + 1/m_j).
// With the surface correction c (not empty), the same recipe on the corrected force:
//   S_i = sum_j omega w V_j (beta_ij b_i + beta_ji b_j)
//       + sum_j omega |xi| w V_j (|3K alpha_ij - 5G beta_ij| D_i / m_i + 15 G alpha_ij DQ_i /
//       m_i^2)
//       + sum_j omega |xi| w V_j (|3K alpha_ji - 5G beta_ji| D_j / m_j + 15 G alpha_ji DQ_j /
//       m_j^2),
//   D_i = (3 / m_i) sum_j alpha_ij omega |xi| w V_j,
//   DQ_i = sum_j |beta_ij - alpha_ij m_beta,i / m_i| omega |xi| w V_j.
std::vector<double> lps_stiffness_sum(const BondFamily& bonds, const Body& body, double K, double G,
                                      const std::vector<double>& m,
                                      const LpsSurfaceCorrection* c = nullptr);

// Strain energy, J: sum_i V_i (K theta_i^2 / 2 + (15 G / (2 m_i)) sum_j omega (e^d)^2 w V_j),
// both directions of each intact bond, at `position` (with the correction's alpha and beta
// when c is given).
double lps_strain_energy(const BondFamily& bonds, const Body& body, double K, double G,
                         const std::vector<double>& m, const std::vector<double>& position,
                         const LpsSurfaceCorrection* c = nullptr);

}  // namespace peridyn::detail
