#include "pmb_force.hpp"

#include <omp.h>

#include <cmath>
#include <type_traits>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

namespace peridyn::detail {

PmbForce::PmbForce(double micromodulus, double critical_stretch, int threads, Kernel kernel)
    : c_(micromodulus),
      s0_(critical_stretch),
      threads_(threads > 0 ? threads : omp_get_max_threads()),
      kernel_(simd_available() ? kernel : Kernel::scalar) {}

bool PmbForce::simd_available() {
#if defined(__AVX512F__)
    return true;
#else
    return false;
#endif
}

void PmbForce::partition(const BondFamily& bonds) {
    const std::int64_t groups = bonds.group_count();
    const std::int64_t total = bonds.group_slot[groups];
    group_block_.assign(threads_ + 1, groups);
    group_block_[0] = 0;
    std::int64_t g = 0;
    for (int t = 1; t < threads_; ++t) {
        const std::int64_t target = total * t / threads_;
        while (g < groups && bonds.group_slot[g] < target) ++g;
        group_block_[t] = g;
    }
    scratch_.assign(threads_, BigVector<double>());
}

namespace {

constexpr int Lanes = BondFamily::lanes;

// Groups g0 .. g1 of the family, one bond at a time (the reference kernel).
// F[i] and F[j] are accumulated in the thread's own force density
// (FX, FY, FZ: j > i, so only this block's particles and later ones are
// touched). s = (r - L) / L and f = c s w / r are folded into one division.
template <bool UniformVolume, bool Breaking>
std::int64_t accumulate_groups(std::int64_t g0, std::int64_t g1, const std::int64_t* group_slot, const std::int32_t* offset,
                               const std::uint8_t* mask, const double* len0, float* weight,
                               const double* X, const double* Y, const double* Z,
                               const double* vol, double c, double s0, double* FX, double* FY,
                               double* FZ) {
    std::int64_t broken = 0;
    const double cv = UniformVolume ? c * vol[0] : c;
    for (std::int64_t g = g0; g < g1; ++g) {
        const std::int64_t i0 = Lanes * g;
        for (std::int64_t s = group_slot[g]; s < group_slot[g + 1]; ++s) {
            const std::int64_t d = offset[s];
            for (int l = 0; l < Lanes; ++l) {
                if (!(mask[s] >> l & 1u)) continue;
                const std::int64_t i = i0 + l, j = i + d, b = Lanes * s + l;
                const double dx = X[j] - X[i], dy = Y[j] - Y[i], dz = Z[j] - Z[i];
                const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
                const double L = len0[b];
                const double stretch_num = r - L;  // s = stretch_num / L
                const float w_old = weight[b];
                const bool breaks =
                    Breaking && stretch_num > s0 * L;  // mu: 1 -> 0 the first step s > s0, for good
                broken += (breaks && w_old != 0.0f) ? 1 : 0;
                const float w = breaks ? 0.0f : w_old;
                if (Breaking) weight[b] = w;
                const double k = cv * stretch_num * double(w) / (L * r);
                const double vi = UniformVolume ? 1.0 : vol[i];
                const double vj = UniformVolume ? 1.0 : vol[j];
                FX[i] += k * vj * dx;
                FY[i] += k * vj * dy;
                FZ[i] += k * vj * dz;
                FX[j] -= k * vi * dx;
                FY[j] -= k * vi * dy;
                FZ[j] -= k * vi * dz;
            }
        }
    }
    return broken;
}

#if defined(__AVX512F__)
// The same groups, one slot (eight bonds of eight consecutive particles to
// eight consecutive partners) per iteration in AVX-512 registers: the
// partners' positions are three contiguous loads, the stretch, the break
// test and the force factor are computed for eight bonds at once (IEEE sqrt
// and divide, the same operations as the scalar kernel), the reactions are
// three contiguous read-modify-writes, and the group's own forces stay in
// registers until the group ends. Empty lanes are masked off.
// Measured on AMD Zen 4 (bench/kernel_bench, same run): 5.1x the scalar
// kernel at 1e6 particles, 1.1e9 bonds/s on one core; the row kernel with
// gathered positions it replaces ran 1.2x. Of its time, the three reaction
// read-modify-writes cost about 40 % (the kernel without them, a ceiling,
// runs 1.6-1.9x) and sqrt + divide about 20 %. Tried and dropped: 1/r by
// rsqrt14 and two Newton steps with 1/|xi| stored (no faster, and 10x the
// round-off in the force); the reactions of a run of consecutive offsets
// summed in registers and stored once per run (0.8x: the permutes and the
// data-dependent run ends cost more than the stores); two slots unrolled
// (0.9x); unmasked stores for full slots (no change). Slots in plain
// ascending offset order instead of interleaved runs: 0.8x.
// Only the order in which a particle's force is summed differs from the
// scalar kernel.
template <bool UniformVolume, bool Breaking>
std::int64_t accumulate_groups_avx512(std::int64_t g0, std::int64_t g1, std::int64_t n,
                                      const std::int64_t* group_slot, const std::int32_t* offset,
                                      const std::uint8_t* mask, const double* len0, float* weight,
                                      const double* X, const double* Y, const double* Z,
                                      const double* vol, double c, double s0, double* FX,
                                      double* FY, double* FZ) {
    std::int64_t broken = 0;
    const double cv = UniformVolume ? c * vol[0] : c;
    const __m512d vcv = _mm512_set1_pd(cv), vs0 = _mm512_set1_pd(s0), one = _mm512_set1_pd(1.0);
    for (std::int64_t g = g0; g < g1; ++g) {
        const std::int64_t i0 = Lanes * g;
        const __mmask8 gm = n - i0 >= Lanes ? __mmask8(0xff) : __mmask8((1u << (n - i0)) - 1u);
        const __m512d xi = _mm512_maskz_loadu_pd(gm, X + i0), yi = _mm512_maskz_loadu_pd(gm, Y + i0),
                      zi = _mm512_maskz_loadu_pd(gm, Z + i0);
        __m512d vi = one;
        if (!UniformVolume) vi = _mm512_mask_loadu_pd(one, gm, vol + i0);
        __m512d fx = _mm512_setzero_pd(), fy = _mm512_setzero_pd(), fz = _mm512_setzero_pd();
        for (std::int64_t s = group_slot[g]; s < group_slot[g + 1]; ++s) {
            const __mmask8 k = mask[s];
            const std::int64_t j0 = i0 + offset[s];
            const __m512d dx = _mm512_sub_pd(_mm512_maskz_loadu_pd(k, X + j0), xi);
            const __m512d dy = _mm512_sub_pd(_mm512_maskz_loadu_pd(k, Y + j0), yi);
            const __m512d dz = _mm512_sub_pd(_mm512_maskz_loadu_pd(k, Z + j0), zi);
            // |xi + eta|^2 in the operation order GCC gives the scalar kernel
            // (and the bond family's |xi|), so a rigidly moved bond has r == L.
            // Empty lanes get r = L = 1 and w = 0: no force, no NaN.
            const __m512d r = _mm512_mask_sqrt_pd(
                one, k, _mm512_fmadd_pd(dz, dz, _mm512_fmadd_pd(dx, dx, _mm512_mul_pd(dy, dy))));
            const __m512d L = _mm512_loadu_pd(len0 + Lanes * s);
            const __m512d sn = _mm512_sub_pd(r, L);
            __m512d w = _mm512_cvtps_pd(_mm256_loadu_ps(weight + Lanes * s));
            if (Breaking) {
                const __mmask8 breaks =
                    _mm512_mask_cmp_pd_mask(k, sn, _mm512_mul_pd(vs0, L), _CMP_GT_OQ);
                if (breaks) {
                    const __mmask8 was_intact =
                        _mm512_mask_cmp_pd_mask(k, w, _mm512_setzero_pd(), _CMP_NEQ_OQ);
                    broken += __builtin_popcount(unsigned(breaks & was_intact));
                    w = _mm512_mask_blend_pd(breaks, w, _mm512_setzero_pd());
                    _mm256_storeu_ps(weight + Lanes * s, _mm512_cvtpd_ps(w));
                }
            }
            const __m512d kk =
                _mm512_div_pd(_mm512_mul_pd(_mm512_mul_pd(vcv, sn), w), _mm512_mul_pd(L, r));
            __m512d kj = kk, ki = kk;
            if (!UniformVolume) {
                kj = _mm512_mul_pd(kk, _mm512_mask_loadu_pd(one, k, vol + j0));
                ki = _mm512_mul_pd(kk, vi);
            }
            fx = _mm512_fmadd_pd(kj, dx, fx);
            fy = _mm512_fmadd_pd(kj, dy, fy);
            fz = _mm512_fmadd_pd(kj, dz, fz);
            _mm512_mask_storeu_pd(FX + j0, k,
                                  _mm512_fnmadd_pd(ki, dx, _mm512_maskz_loadu_pd(k, FX + j0)));
            _mm512_mask_storeu_pd(FY + j0, k,
                                  _mm512_fnmadd_pd(ki, dy, _mm512_maskz_loadu_pd(k, FY + j0)));
            _mm512_mask_storeu_pd(FZ + j0, k,
                                  _mm512_fnmadd_pd(ki, dz, _mm512_maskz_loadu_pd(k, FZ + j0)));
        }
        _mm512_mask_storeu_pd(FX + i0, gm, _mm512_add_pd(fx, _mm512_maskz_loadu_pd(gm, FX + i0)));
        _mm512_mask_storeu_pd(FY + i0, gm, _mm512_add_pd(fy, _mm512_maskz_loadu_pd(gm, FY + i0)));
        _mm512_mask_storeu_pd(FZ + i0, gm, _mm512_add_pd(fz, _mm512_maskz_loadu_pd(gm, FZ + i0)));
    }
    return broken;
}
#endif

// Calls rows(uniform_volume, breaking) with both flags as compile-time constants.
template <class Rows>
std::int64_t with_flags(bool uniform, bool breaking, Rows& rows) {
    using yes = std::true_type;
    using no = std::false_type;
    if (uniform) return breaking ? rows(yes{}, yes{}) : rows(yes{}, no{});
    return breaking ? rows(no{}, yes{}) : rows(no{}, no{});
}

}  // namespace

std::int64_t PmbForce::compute_raw(BondFamily& bonds, const double* position, const double* volume,
                                   std::int64_t n, double* force_density, bool breaking) {
    if (uniform_volume_ < 0) {
        uniform_volume_ = 1;
        for (std::int64_t i = 1; i < n; ++i)
            if (volume[i] != volume[0]) uniform_volume_ = 0;
    }
    const bool uniform = uniform_volume_ == 1;
    // Positions and forces in structure-of-arrays form, each array padded by
    // one group so that a masked vector never reaches past its end.
    const std::int64_t np = n + Lanes;
    if (soa_.size() != std::size_t(3 * np)) soa_.assign(3 * np, 0.0);
    double* X = soa_.data();
    double* Y = X + np;
    double* Z = Y + np;
    std::int64_t broken = 0;
#pragma omp parallel num_threads(threads_) reduction(+ : broken)
    {
        const int t = omp_get_thread_num();
        const std::int64_t g_lo = group_block_[t], g_hi = group_block_[t + 1];
        auto& S = scratch_[t];
        double* FX = S.data();
        double* FY = FX + np;
        double* FZ = FY + np;
        // Thread t writes only to particles >= 8 g_lo (j > i >= 8 g_lo). The
        // reduction below hands those entries back zeroed for the next call.
        if (S.size() != std::size_t(3 * np)) {
            S.resize(3 * np);
            FX = S.data(), FY = FX + np, FZ = FY + np;
            for (std::int64_t p = 0; p < np; ++p) FX[p] = FY[p] = FZ[p] = 0.0;
        }
#pragma omp for schedule(static)
        for (std::int64_t p = 0; p < n; ++p) {
            X[p] = position[3 * p];
            Y[p] = position[3 * p + 1];
            Z[p] = position[3 * p + 2];
        }  // implicit barrier
        auto groups = [&](auto uniform_volume, auto breaks) {
            constexpr bool U = decltype(uniform_volume)::value, B = decltype(breaks)::value;
#if defined(__AVX512F__)
            if (kernel_ == Kernel::simd)
                return accumulate_groups_avx512<U, B>(
                    g_lo, g_hi, n, bonds.group_slot.data(), bonds.offset.data(), bonds.mask.data(),
                    bonds.length0.data(), bonds.weight.data(), X, Y, Z, volume, c_, s0_, FX, FY, FZ);
#endif
            return accumulate_groups<U, B>(g_lo, g_hi, bonds.group_slot.data(),
                                           bonds.offset.data(), bonds.mask.data(),
                                           bonds.length0.data(), bonds.weight.data(), X, Y, Z,
                                           volume, c_, s0_, FX, FY, FZ);
        };
        broken += with_flags(uniform, breaking, groups);
#pragma omp barrier
        // Fixed-order reduction of the private blocks: same result every run.
#pragma omp for schedule(static)
        for (std::int64_t p = 0; p < n; ++p) {
            double sx = 0, sy = 0, sz = 0;
            for (int u = 0; u < threads_; ++u) {
                if (p < Lanes * group_block_[u]) break;
                double* Q = scratch_[u].data();
                sx += Q[p], sy += Q[np + p], sz += Q[2 * np + p];
                Q[p] = Q[np + p] = Q[2 * np + p] = 0.0;
            }
            force_density[3 * p] = sx;
            force_density[3 * p + 1] = sy;
            force_density[3 * p + 2] = sz;
        }
    }
    return broken;
}

std::int64_t PmbForce::break_overstretched(BondFamily& bonds,
                                           const std::vector<double>& position) const {
    const std::int64_t n = static_cast<std::int64_t>(position.size()) / 3;
    std::int64_t broken = 0;
    // Rows write only their own lanes' weights: no two particles share a bond slot lane.
#pragma omp parallel for schedule(static) num_threads(threads_) reduction(+ : broken)
    for (std::int64_t i = 0; i < n; ++i) {
        bonds.for_each_in_row(i, [&](std::int64_t b, std::int32_t j) {
            if (bonds.weight[b] == 0.0f) return;
            double r2 = 0;
            for (int k = 0; k < 3; ++k) {
                const double d = position[3 * std::int64_t(j) + k] - position[3 * i + k];
                r2 += d * d;
            }
            if (std::sqrt(r2) - bonds.length0[b] > s0_ * bonds.length0[b]) {
                bonds.weight[b] = 0.0f;
                ++broken;
            }
        });
    }
    return broken;
}

std::vector<double> stiffness_sum(const BondFamily& bonds, const Body& body, double micromodulus) {
    const std::int64_t n = body.size();
    std::vector<double> sum(n, 0.0);
    for (std::int64_t i = 0; i < n; ++i) {
        bonds.for_each_in_row(i, [&](std::int64_t b, std::int32_t j) {
            const double k = micromodulus / bonds.length0[b] * bonds.weight[b];
            sum[i] += k * body.volume[j];
            sum[j] += k * body.volume[i];
        });
    }
    return sum;
}

}  // namespace peridyn::detail
