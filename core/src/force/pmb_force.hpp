// The bond kernel: PMB pairwise forces with irreversible breaking.
//   f = mu * c * s * (xi + eta) / |xi + eta|,  s = (|xi + eta| - |xi|) / |xi|
//   L_i = sum_j f_ij V_j w_ij   (w: partial-volume fraction; mu folded into w)
// Each bond is evaluated once per step and its force applied to both ends.
#pragma once

#include <cstdint>
#include <vector>

#include "body.hpp"

namespace peridyn::detail {

class PmbForce {
public:
    // scalar: one bond at a time (the reference). simd: one slot (eight
    // bonds) per iteration with AVX-512 when the build targets it, as two
    // four-lane halves with AVX2 + FMA, else scalar (simd_kernel.hpp).
    enum class Kernel { scalar, simd };
    PmbForce(double micromodulus, double critical_stretch, int threads,
             Kernel kernel = Kernel::simd);
    static bool simd_available();
    static const char* simd_name();  // "avx512", "avx2" or "scalar"
    Kernel kernel() const { return kernel_; }

    // Splits the groups into contiguous, slot-balanced blocks, one per thread.
    void partition(const BondFamily& bonds);

    // Internal force density L (3 per particle, N/m^3) at current positions
    // `position` (3 per particle). Bonds whose stretch exceeds s0 are broken
    // before their force is applied. Returns the number of bonds broken now.
    // Deterministic for a given thread count.
    // With breaking = false no bond breaks (relaxation iterations of ADR).
    // Any contiguous containers (std::vector, BigVector) of 3N, N and 3N doubles.
    template <class Position, class Volume, class Force>
    std::int64_t compute(BondFamily& bonds, const Position& position, const Volume& volume,
                         Force& force_density, bool breaking = true) {
        return compute_raw(bonds, position.data(), volume.data(),
                           static_cast<std::int64_t>(volume.size()), force_density.data(),
                           breaking);
    }
    std::int64_t compute_raw(BondFamily& bonds, const double* position, const double* volume,
                             std::int64_t n, double* force_density, bool breaking);

    // Breaks every intact bond stretched beyond s0 at `position`; returns how many.
    std::int64_t break_overstretched(BondFamily& bonds, const std::vector<double>& position) const;

    int threads() const { return threads_; }
    double micromodulus() const { return c_; }
    // The largest stretch (r - |xi|) / |xi| of an intact bond at `position` (0 with none).
    double max_stretch(const BondFamily& bonds, const std::vector<double>& position) const;
    double critical_stretch() const { return s0_; }

private:
    double c_, s0_;
    int threads_;
    Kernel kernel_;
    std::vector<std::int64_t> group_block_;  // threads+1 group boundaries
    std::vector<BigVector<double>> scratch_; // per thread: private force density, x | y | z
    BigVector<double> soa_;                  // positions, x | y | z
    int uniform_volume_ = -1;                  // -1 unknown, 0 no, 1 all particles share V
};

// The groups split into contiguous, slot-balanced blocks: threads + 1 group boundaries.
std::vector<std::int64_t> slot_balanced_blocks(const BondFamily& bonds, int threads);

// Entry p of the threads' private force arrays (x | y | z blocks of np each), summed in
// thread order (deterministic for a thread count) into force_density[3p..3p+2] and
// zeroed for the next call. Thread u wrote only particles >= 8 block[u].
inline void gather_private_forces(std::int64_t p, std::int64_t np, const std::vector<std::int64_t>& block,
                                  std::vector<BigVector<double>>& scratch, double* force_density) {
    double sx = 0, sy = 0, sz = 0;
    for (std::size_t u = 0; u < scratch.size(); ++u) {
        if (p < BondFamily::lanes * block[u]) break;
        double* Q = scratch[u].data();
        sx += Q[p], sy += Q[np + p], sz += Q[2 * np + p];
        Q[p] = Q[np + p] = Q[2 * np + p] = 0.0;
    }
    force_density[3 * p] = sx;
    force_density[3 * p + 1] = sy;
    force_density[3 * p + 2] = sz;
}

// sum over both ends' bonds of (c / |xi|) V_other w: the stiffness bound per particle.
std::vector<double> stiffness_sum(const BondFamily& bonds, const Body& body, double micromodulus);

}  // namespace peridyn::detail
