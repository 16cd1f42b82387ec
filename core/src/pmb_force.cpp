#include "pmb_force.hpp"

#include <cmath>
#include <type_traits>

#include <omp.h>

namespace peridyn::detail {

PmbForce::PmbForce(double micromodulus, double critical_stretch, int threads)
    : c_(micromodulus), s0_(critical_stretch), threads_(threads > 0 ? threads : omp_get_max_threads()) {}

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
    scratch_.assign(threads_ > 1 ? threads_ - 1 : 0, std::vector<double>());
    for (int t = 1; t < threads_; ++t) scratch_[t - 1].assign(3 * n, 0.0);
}

namespace {

// One row block of the half list: F[i] accumulates in registers, F[j] is
// scattered (j > i, so only this block's rows and later ones are touched).
// s = (r - L) / L and f = c s w / r are folded into one division. (An
// `omp simd` version with emulated gathers measured no faster on AVX-512.)
template <bool UniformVolume, bool Breaking>
std::int64_t accumulate_rows(std::int64_t lo, std::int64_t hi, const std::int64_t* row, const std::int32_t* nbr,
                             const double* len0, float* weight, const double* pos, const double* vol, double c,
                             double s0, double* F) {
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
            const bool breaks = Breaking && stretch_num > s0 * L;  // mu: 1 -> 0 the first step s > s0, for good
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

}  // namespace

std::int64_t PmbForce::compute(BondFamily& bonds, const std::vector<double>& position,
                               const std::vector<double>& volume, std::vector<double>& force_density,
                               bool breaking) {
    const std::int64_t n = static_cast<std::int64_t>(volume.size());
    const std::int64_t* row = bonds.row_start.data();
    const std::int32_t* nbr = bonds.neighbour.data();
    const double* len0 = bonds.length0.data();
    float* weight = bonds.weight.data();
    const double* pos = position.data();
    const double* vol = volume.data();
    if (uniform_volume_ < 0) {
        uniform_volume_ = 1;
        for (std::int64_t i = 1; i < n; ++i)
            if (volume[i] != volume[0]) uniform_volume_ = 0;
    }
    const bool uniform = uniform_volume_ == 1;
    std::int64_t broken = 0;

#pragma omp parallel num_threads(threads_) reduction(+ : broken)
    {
        const int t = omp_get_thread_num();
        const std::int64_t lo = row_block_[t], hi = row_block_[t + 1];
        // Thread t writes only to particles >= lo (j > i >= lo).
        double* F = t == 0 ? force_density.data() : scratch_[t - 1].data();
        for (std::int64_t k = 3 * lo; k < 3 * n; ++k) F[k] = 0.0;
        auto rows = [&](auto uniform_volume, auto breaks) {
            return accumulate_rows<decltype(uniform_volume)::value, decltype(breaks)::value>(
                lo, hi, row, nbr, len0, weight, pos, vol, c_, s0_, F);
        };
        using yes = std::true_type;
        using no = std::false_type;
        if (uniform) broken += breaking ? rows(yes{}, yes{}) : rows(yes{}, no{});
        else broken += breaking ? rows(no{}, yes{}) : rows(no{}, no{});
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

std::int64_t PmbForce::break_overstretched(BondFamily& bonds, const std::vector<double>& position) const {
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
