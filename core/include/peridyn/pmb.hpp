// Closed-form relations of the 3D prototype microelastic brittle (PMB) model.
#pragma once

#include <cmath>
#include <numbers>

namespace peridyn::pmb {

// c = 18 K / (pi delta^4) = 12 E / (pi delta^4) for the Poisson ratio 1/4 of bond-based 3D PMB.
inline double micromodulus(double E, double delta) {
    return 12.0 * E / (std::numbers::pi * std::pow(delta, 4));
}

inline double bulk_modulus(double E) { return 2.0 * E / 3.0; }  // E / (3 (1 - 2 nu)), nu = 1/4

// The study's rule.
inline double critical_stretch_from_strength(double sigma_max, double E) { return sigma_max / E; }

// Silling & Askari (2005): s0 = sqrt(5 G0 / (9 K delta)).
inline double critical_stretch_from_energy(double G0, double E, double delta) {
    return std::sqrt(5.0 * G0 / (9.0 * bulk_modulus(E) * delta));
}

// The energy release rate a given s0 implies: G0 = pi c s0^2 delta^5 / 10.
inline double energy_release_rate(double c, double s0, double delta) {
    return std::numbers::pi * c * s0 * s0 * std::pow(delta, 5) / 10.0;
}

// Classical strain energy density of an isotropic solid (nu = 1/4) under strain eps.
inline double classical_energy_density_uniaxial_stretch_all(double E, double s) {
    // Isotropic expansion eps_ij = s delta_ij: W = 9/2 K s^2.
    return 4.5 * bulk_modulus(E) * s * s;
}

}  // namespace peridyn::pmb
