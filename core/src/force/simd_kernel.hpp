// Which vector path the bond kernels (pmb_force.cpp, lps_force.cpp) are built with,
// chosen at compile time from the target the compiler was given (-march=...):
//   PERIDYN_KERNEL_AVX512  AVX-512F: one slot (eight lanes) per masked vector
//   PERIDYN_KERNEL_AVX2    AVX2 + FMA: each slot as two halves of four lanes
//   neither                the scalar reference only
// PERIDYN_SCALAR_BOND_KERNEL (CMake: -DPERIDYN_SIMD_KERNEL=OFF) forces the scalar path.
#pragma once

#if !defined(PERIDYN_SCALAR_BOND_KERNEL) && defined(__AVX512F__)
#define PERIDYN_KERNEL_AVX512 1
#include <immintrin.h>
#elif !defined(PERIDYN_SCALAR_BOND_KERNEL) && defined(__AVX2__) && defined(__FMA__)
#define PERIDYN_KERNEL_AVX2 1
#include <immintrin.h>

#include <cstdint>

namespace peridyn::detail::avx2 {

// Four lanes of a slot, bits b (bit l: lane l) as a vector mask (all-ones lanes).
inline __m256i lane_mask(unsigned b) {
    alignas(32) static constexpr std::int64_t table[16][4] = {
        {0, 0, 0, 0},   {-1, 0, 0, 0},   {0, -1, 0, 0},   {-1, -1, 0, 0},
        {0, 0, -1, 0},  {-1, 0, -1, 0},  {0, -1, -1, 0},  {-1, -1, -1, 0},
        {0, 0, 0, -1},  {-1, 0, 0, -1},  {0, -1, 0, -1},  {-1, -1, 0, -1},
        {0, 0, -1, -1}, {-1, 0, -1, -1}, {0, -1, -1, -1}, {-1, -1, -1, -1}};
    return _mm256_load_si256(reinterpret_cast<const __m256i*>(table[b]));
}

// The masked lanes of p[0..3], zero elsewhere; masked-off lanes are never read.
inline __m256d load(__m256i m, const double* p) { return _mm256_maskload_pd(p, m); }
// The masked lanes of p[0..3], `other` elsewhere.
inline __m256d load_or(__m256d other, __m256i m, const double* p) {
    return _mm256_blendv_pd(other, _mm256_maskload_pd(p, m), _mm256_castsi256_pd(m));
}
// v in the masked lanes, +0 elsewhere.
inline __m256d keep(__m256i m, __m256d v) { return _mm256_and_pd(_mm256_castsi256_pd(m), v); }

}  // namespace peridyn::detail::avx2
#endif

namespace peridyn::detail {
// "avx512", "avx2" or "scalar": the path PmbForce/LpsForce's simd kernel takes in this build.
constexpr const char* simd_kernel_name() {
#if defined(PERIDYN_KERNEL_AVX512)
    return "avx512";
#elif defined(PERIDYN_KERNEL_AVX2)
    return "avx2";
#else
    return "scalar";
#endif
}
}  // namespace peridyn::detail
