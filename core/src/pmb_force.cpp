#include "pmb_force.hpp"

#include <cmath>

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

std::int64_t PmbForce::compute(BondFamily& bonds, const std::vector<double>& position,
                               const std::vector<double>& volume, std::vector<double>& force_density) {
    const std::int64_t n = static_cast<std::int64_t>(volume.size());
    const std::int64_t* row = bonds.row_start.data();
    const std::int32_t* nbr = bonds.neighbour.data();
    const double* len0 = bonds.length0.data();
    float* weight = bonds.weight.data();
    const double* pos = position.data();
    const double* vol = volume.data();
    const double c = c_, s0 = s0_;
    std::int64_t broken = 0;

#pragma omp parallel num_threads(threads_) reduction(+ : broken)
    {
        const int t = omp_get_thread_num();
        const std::int64_t lo = row_block_[t], hi = row_block_[t + 1];
        // Thread t writes only to particles >= lo (j > i >= lo).
        double* F = t == 0 ? force_density.data() : scratch_[t - 1].data();
        for (std::int64_t k = 3 * lo; k < 3 * n; ++k) F[k] = 0.0;

        for (std::int64_t i = lo; i < hi; ++i) {
            const double xi = pos[3 * i], yi = pos[3 * i + 1], zi = pos[3 * i + 2];
            const double vi = vol[i];
            double fx = 0, fy = 0, fz = 0;
            for (std::int64_t b = row[i]; b < row[i + 1]; ++b) {
                const std::int64_t j = nbr[b];
                const double dx = pos[3 * j] - xi, dy = pos[3 * j + 1] - yi, dz = pos[3 * j + 2] - zi;
                const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
                const double s = (r - len0[b]) / len0[b];
                double w = weight[b];
                if (s > s0 && w != 0.0f) {  // mu: 1 -> 0 the first step s > s0, for good
                    weight[b] = 0.0f;
                    w = 0.0;
                    ++broken;
                }
                const double k = c * s * w / r;
                fx += k * vol[j] * dx;
                fy += k * vol[j] * dy;
                fz += k * vol[j] * dz;
                F[3 * j] -= k * vi * dx;
                F[3 * j + 1] -= k * vi * dy;
                F[3 * j + 2] -= k * vi * dz;
            }
            F[3 * i] += fx;
            F[3 * i + 1] += fy;
            F[3 * i + 2] += fz;
        }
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
