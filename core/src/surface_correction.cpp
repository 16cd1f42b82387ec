// Surface correction by the energy method (Madenci & Oterkus 2014; Le & Bobaru 2018):
// particles near a free surface miss part of their family and are too soft.
// Under a uniform uniaxial strain eps along k, the classical energy density is
// W_k = (lambda + 2 mu) eps^2 / 2 = 0.6 E eps^2 (nu = 1/4); each particle's
// peridynamic density W_k,i = sum_j (c s^2 |xi| / 4) V_j w gives the factor
// g_k,i = W_k / W_k,i. A bond takes G_k = (g_k,i + g_k,j) / 2 per direction,
// combined along its direction n as 1 / sqrt(sum_k (n_k / G_k)^2) (BondFamily::weight_of
// and the bond kernel, from the per-particle factors stored here).
#include <cmath>
#include <stdexcept>

#include "simulation_impl.hpp"

namespace peridyn::detail {

void SimulationState::apply_surface_correction() {
    if (!bonds.classes_by_direction)
        throw std::logic_error(
            "surface correction on a bond family whose classes ignore the bond direction");
    const std::int64_t n = body.size();
    const double c = force.micromodulus();
    const double eps = 1e-3;  // any small strain: the ratio does not depend on it to first order
    std::vector<double> W(3 * n, 0.0);
    for (std::int64_t i = 0; i < n; ++i) {
        bonds.for_each_in_row(i, [&](std::int64_t b, std::int32_t j) {
            const double L = bonds.length0_of(b);
            for (int k = 0; k < 3; ++k) {
                double r2 = 0;
                for (int m = 0; m < 3; ++m) {
                    const double d = (body.reference[3 * j + m] - body.reference[3 * i + m]) * (m == k ? 1 + eps : 1);
                    r2 += d * d;
                }
                const double s = (std::sqrt(r2) - L) / L;
                const double e = 0.25 * c * s * s * L * bonds.partial_volume_of(b);
                W[3 * i + k] += e * body.volume[j];
                W[3 * j + k] += e * body.volume[i];
            }
        });
    }
    // g_k,i per particle; the kernel combines both ends' factors per bond.
    const double classical = 0.6 * cs.material.E * eps * eps;
    const std::int64_t np = bonds.padded_particles();
    bonds.surface_factor.assign(3 * np, 1.0);
    for (std::int64_t i = 0; i < n; ++i)
        for (int k = 0; k < 3; ++k)
            bonds.surface_factor[k * np + i] = W[3 * i + k] > 0 ? classical / W[3 * i + k] : 1.0;
}

}  // namespace peridyn::detail
