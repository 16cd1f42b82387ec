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
    const std::int64_t n = static_cast<std::int64_t>(bonds.row_start.size()) - 1;
    const std::int64_t total = bonds.row_start[n];
    row_block_.assign(threads_ + 1, n);
    row_block_[0] = 0;
    std::int64_t i = 0;
    for (int t = 1; t < threads_; ++t) {
        const std::int64_t target = total * t / threads_;
        while (i < n && bonds.row_start[i] < target) ++i;
        row_block_[t] = i;
    }
    scratch_.assign(threads_ > 1 ? threads_ - 1 : 0, BigVector<double>());
    // The scalar kernel's private buffers (threads > 0; thread 0 writes the result in place).
    // The AVX-512 kernel keeps padded ones of its own (scratch4_), sized on first use.
    if (kernel_ == Kernel::scalar)
        for (int t = 1; t < threads_; ++t) scratch_[t - 1].assign(3 * n, 0.0);
}

namespace {

// One row block of the half list: F[i] accumulates in registers, F[j] is
// scattered (j > i, so only this block's rows and later ones are touched).
// s = (r - L) / L and f = c s w / r are folded into one division. (An
// `omp simd` version with emulated gathers measured no faster on AVX-512.)
template <bool UniformVolume, bool Breaking>
std::int64_t accumulate_rows(std::int64_t lo, std::int64_t hi, const std::int64_t* row,
                             const std::int32_t* nbr, const double* len0, float* weight,
                             const double* pos, const double* vol, double c, double s0, double* F) {
    std::int64_t broken = 0;
    const double cv = UniformVolume ? c * vol[0] : c;
    for (std::int64_t i = lo; i < hi; ++i) {
        const double xi = pos[3 * i], yi = pos[3 * i + 1], zi = pos[3 * i + 2];
        const double vi = UniformVolume ? 1.0 : vol[i];
        double fx = 0, fy = 0, fz = 0;
        const std::int64_t b0 = row[i], b1 = row[i + 1];
        for (std::int64_t b = b0; b < b1; ++b) {
            const std::int64_t j = nbr[b];
            const double dx = pos[3 * j] - xi, dy = pos[3 * j + 1] - yi, dz = pos[3 * j + 2] - zi;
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
            const double vj = UniformVolume ? 1.0 : vol[j];
            fx += k * vj * dx;
            fy += k * vj * dy;
            fz += k * vj * dz;
            F[3 * j] -= k * vi * dx;
            F[3 * j + 1] -= k * vi * dy;
            F[3 * j + 2] -= k * vi * dz;
        }
        F[3 * i] += fx;
        F[3 * i + 1] += fy;
        F[3 * i + 2] += fz;
    }
    return broken;
}

#if defined(__AVX512F__)
// The same rows, eight bonds per iteration in AVX-512 registers: the
// neighbours' positions are gathered, the stretch, the break test and the
// force factor are computed for eight bonds at once (IEEE sqrt and divide,
// the same operations as the scalar kernel). The force density it writes is
// padded to four doubles per particle (x, y, z, 0), so that the reaction on
// each j is one 256-bit load, subtract and store of F[4j..4j+3]; compute()
// folds the padded buffers back into the 3-wide force density.
// Measured on AMD Zen 4 (bench/kernel_bench, same run, best of several):
// 1.18-1.22x the scalar kernel at 2e5-1e6 particles. Dropped variants: the
// reaction by scalar stores from a lane buffer 1.11-1.15x; a hardware
// gather + scatter of F[j] 0.85x; masked three-wide read-modify-writes of
// an unpadded F 0.77x (the next row reads those F[j] back before the masked
// stores retire). Without any reaction writes (a ceiling, not a kernel) it
// would run 1.67x. Only the order in which a row's own force is summed
// differs from the scalar kernel.
template <bool UniformVolume, bool Breaking>
std::int64_t accumulate_rows_avx512(std::int64_t lo, std::int64_t hi, const std::int64_t* row,
                                    const std::int32_t* nbr, const double* len0, float* weight,
                                    const double* pos, const double* vol, double c, double s0,
                                    double* F) {
    std::int64_t broken = 0;
    const double cv = UniformVolume ? c * vol[0] : c;
    const __m512d vcv = _mm512_set1_pd(cv), vs0 = _mm512_set1_pd(s0);
    for (std::int64_t i = lo; i < hi; ++i) {
        const __m512d xi = _mm512_set1_pd(pos[3 * i]), yi = _mm512_set1_pd(pos[3 * i + 1]),
                      zi = _mm512_set1_pd(pos[3 * i + 2]);
        const double vi = UniformVolume ? 1.0 : vol[i];
        __m512d fx = _mm512_setzero_pd(), fy = _mm512_setzero_pd(), fz = _mm512_setzero_pd();
        const std::int64_t b0 = row[i], b1 = row[i + 1];
        for (std::int64_t b = b0; b < b1; b += 8) {
            const int m = b1 - b < 8 ? int(b1 - b) : 8;
            const __mmask8 k = static_cast<__mmask8>((1u << m) - 1u);
            const __m256i j = _mm256_maskz_loadu_epi32(k, nbr + b);
            const __m256i j3 = _mm256_add_epi32(_mm256_add_epi32(j, j), j);
            const __m512d dx = _mm512_sub_pd(_mm512_mask_i32gather_pd(xi, k, j3, pos, 8), xi);
            const __m512d dy = _mm512_sub_pd(_mm512_mask_i32gather_pd(yi, k, j3, pos + 1, 8), yi);
            const __m512d dz = _mm512_sub_pd(_mm512_mask_i32gather_pd(zi, k, j3, pos + 2, 8), zi);
            // |xi + eta|^2 in the operation order GCC gives the scalar kernel
            // (and the bond family's |xi|), so a rigidly moved bond has r == L.
            const __m512d r = _mm512_sqrt_pd(
                _mm512_fmadd_pd(dz, dz, _mm512_fmadd_pd(dx, dx, _mm512_mul_pd(dy, dy))));
            const __m512d L = _mm512_mask_loadu_pd(_mm512_set1_pd(1.0), k, len0 + b);
            const __m512d sn = _mm512_sub_pd(r, L);
            __m512d w = _mm512_cvtps_pd(_mm256_maskz_loadu_ps(k, weight + b));
            if (Breaking) {
                const __mmask8 breaks =
                    _mm512_mask_cmp_pd_mask(k, sn, _mm512_mul_pd(vs0, L), _CMP_GT_OQ);
                const __mmask8 was_intact =
                    _mm512_mask_cmp_pd_mask(k, w, _mm512_setzero_pd(), _CMP_NEQ_OQ);
                if (breaks) {
                    broken += __builtin_popcount(unsigned(breaks & was_intact));
                    w = _mm512_mask_blend_pd(breaks, w, _mm512_setzero_pd());
                    _mm256_mask_storeu_ps(weight + b, k, _mm512_cvtpd_ps(w));
                }
            }
            const __m512d kk = _mm512_maskz_div_pd(k, _mm512_mul_pd(_mm512_mul_pd(vcv, sn), w),
                                                   _mm512_mul_pd(L, r));
            __m512d kj = kk, ki = kk;
            if (!UniformVolume) {
                kj = _mm512_mul_pd(kk, _mm512_mask_i32gather_pd(_mm512_setzero_pd(), k, j, vol, 8));
                ki = _mm512_mul_pd(kk, _mm512_set1_pd(vi));
            }
            fx = _mm512_fmadd_pd(kj, dx, fx);
            fy = _mm512_fmadd_pd(kj, dy, fy);
            fz = _mm512_fmadd_pd(kj, dz, fz);
            {
                // (x, y, z, 0) of each lane, by two unpacks and four two-source permutes.
                const __m512d ax = _mm512_mul_pd(ki, dx), ay = _mm512_mul_pd(ki, dy),
                              az = _mm512_mul_pd(ki, dz);
                const __m512d zero = _mm512_setzero_pd();
                const __m512d t0 = _mm512_unpacklo_pd(ax, ay), t1 = _mm512_unpackhi_pd(ax, ay);
                const __m512d u0 = _mm512_unpacklo_pd(az, zero), u1 = _mm512_unpackhi_pd(az, zero);
                const __m512i lo_idx = _mm512_setr_epi64(0, 1, 8, 9, 2, 3, 10, 11);
                const __m512i hi_idx = _mm512_setr_epi64(4, 5, 12, 13, 6, 7, 14, 15);
                const __m512d A = _mm512_permutex2var_pd(t0, lo_idx, u0);  // lanes 0, 2
                const __m512d B = _mm512_permutex2var_pd(t0, hi_idx, u0);  // lanes 4, 6
                const __m512d C = _mm512_permutex2var_pd(t1, lo_idx, u1);  // lanes 1, 3
                const __m512d D = _mm512_permutex2var_pd(t1, hi_idx, u1);  // lanes 5, 7
                auto put = [&](int l, __m256d v) {
                    double* Fj = F + 4 * std::int64_t(nbr[b + l]);
                    _mm256_storeu_pd(Fj, _mm256_sub_pd(_mm256_loadu_pd(Fj), v));
                };
                const __m256d lane[8] = {
                    _mm512_castpd512_pd256(A),    _mm512_castpd512_pd256(C),
                    _mm512_extractf64x4_pd(A, 1), _mm512_extractf64x4_pd(C, 1),
                    _mm512_castpd512_pd256(B),    _mm512_castpd512_pd256(D),
                    _mm512_extractf64x4_pd(B, 1), _mm512_extractf64x4_pd(D, 1)};
                if (m == 8) {
                    put(0, lane[0]);
                    put(1, lane[1]);
                    put(2, lane[2]);
                    put(3, lane[3]);
                    put(4, lane[4]);
                    put(5, lane[5]);
                    put(6, lane[6]);
                    put(7, lane[7]);
                } else {
                    for (int l = 0; l < m; ++l) put(l, lane[l]);
                }
            }
        }
        F[4 * i] += _mm512_reduce_add_pd(fx);
        F[4 * i + 1] += _mm512_reduce_add_pd(fy);
        F[4 * i + 2] += _mm512_reduce_add_pd(fz);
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
    const std::int64_t* row = bonds.row_start.data();
    const std::int32_t* nbr = bonds.neighbour.data();
    const double* len0 = bonds.length0.data();
    float* weight = bonds.weight.data();
    const double* pos = position;
    const double* vol = volume;
    if (uniform_volume_ < 0) {
        uniform_volume_ = 1;
        for (std::int64_t i = 1; i < n; ++i)
            if (volume[i] != volume[0]) uniform_volume_ = 0;
    }
    const bool uniform = uniform_volume_ == 1;
    std::int64_t broken = 0;

#if defined(__AVX512F__)
    if (kernel_ == Kernel::simd) {
        if (scratch4_.size() != std::size_t(threads_))
            scratch4_.assign(threads_, BigVector<double>());
#pragma omp parallel num_threads(threads_) reduction(+ : broken)
        {
            const int t = omp_get_thread_num();
            const std::int64_t lo = row_block_[t], hi = row_block_[t + 1];
            auto& S = scratch4_[t];
            if (S.size() != std::size_t(4 * n)) S.resize(4 * n);
            double* F = S.data();
            for (std::int64_t k = 4 * lo; k < 4 * n; ++k) F[k] = 0.0;
            auto rows = [&](auto uniform_volume, auto breaks) {
                constexpr bool U = decltype(uniform_volume)::value, B = decltype(breaks)::value;
                return accumulate_rows_avx512<U, B>(lo, hi, row, nbr, len0, weight, pos, vol, c_,
                                                    s0_, F);
            };
            broken += with_flags(uniform, breaking, rows);
#pragma omp barrier
#pragma omp for schedule(static)
            for (std::int64_t p = 0; p < n; ++p) {
                double sx = 0, sy = 0, sz = 0;
                for (int u = 0; u < threads_; ++u) {
                    if (p < row_block_[u]) break;
                    const double* Q = scratch4_[u].data() + 4 * p;
                    sx += Q[0], sy += Q[1], sz += Q[2];
                }
                force_density[3 * p] = sx;
                force_density[3 * p + 1] = sy;
                force_density[3 * p + 2] = sz;
            }
        }
        return broken;
    }
#endif
#pragma omp parallel num_threads(threads_) reduction(+ : broken)
    {
        const int t = omp_get_thread_num();
        const std::int64_t lo = row_block_[t], hi = row_block_[t + 1];
        // Thread t writes only to particles >= lo (j > i >= lo).
        double* F = t == 0 ? force_density : scratch_[t - 1].data();
        for (std::int64_t k = 3 * lo; k < 3 * n; ++k) F[k] = 0.0;
        auto rows = [&](auto uniform_volume, auto breaks) {
            constexpr bool U = decltype(uniform_volume)::value, B = decltype(breaks)::value;
            return accumulate_rows<U, B>(lo, hi, row, nbr, len0, weight, pos, vol, c_, s0_, F);
        };
        broken += with_flags(uniform, breaking, rows);
#pragma omp barrier
        if (threads_ > 1) {
            // Fixed-order reduction of the private blocks: same result every run.
#pragma omp for schedule(static)
            for (std::int64_t p = 0; p < n; ++p) {
                double sx = 0, sy = 0, sz = 0;
                for (int u = 1; u < threads_; ++u) {
                    if (p < row_block_[u]) break;
                    const double* S = scratch_[u - 1].data();
                    sx += S[3 * p], sy += S[3 * p + 1], sz += S[3 * p + 2];
                }
                force_density[3 * p] += sx;
                force_density[3 * p + 1] += sy;
                force_density[3 * p + 2] += sz;
            }
        }
    }
    return broken;
}

std::int64_t PmbForce::break_overstretched(BondFamily& bonds,
                                           const std::vector<double>& position) const {
    const std::int64_t n = static_cast<std::int64_t>(bonds.row_start.size()) - 1;
    std::int64_t broken = 0;
#pragma omp parallel for schedule(static) num_threads(threads_) reduction(+ : broken)
    for (std::int64_t i = 0; i < n; ++i) {
        for (std::int64_t b = bonds.row_start[i]; b < bonds.row_start[i + 1]; ++b) {
            if (bonds.weight[b] == 0.0f) continue;
            const std::int64_t j = bonds.neighbour[b];
            double r2 = 0;
            for (int k = 0; k < 3; ++k) {
                const double d = position[3 * j + k] - position[3 * i + k];
                r2 += d * d;
            }
            if (std::sqrt(r2) - bonds.length0[b] > s0_ * bonds.length0[b]) {
                bonds.weight[b] = 0.0f;
                ++broken;
            }
        }
    }
    return broken;
}

std::vector<double> stiffness_sum(const BondFamily& bonds, const Body& body, double micromodulus) {
    const std::int64_t n = body.size();
    std::vector<double> sum(n, 0.0);
    for (std::int64_t i = 0; i < n; ++i) {
        for (std::int64_t b = bonds.row_start[i]; b < bonds.row_start[i + 1]; ++b) {
            const std::int32_t j = bonds.neighbour[b];
            const double k = micromodulus / bonds.length0[b] * bonds.weight[b];
            sum[i] += k * body.volume[j];
            sum[j] += k * body.volume[i];
        }
    }
    return sum;
}

}  // namespace peridyn::detail
