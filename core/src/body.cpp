#include "body.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "geometry.hpp"

namespace peridyn::detail {

namespace {
std::uint64_t spread_bits(std::uint64_t v) {  // 21 bits -> every third bit
    v &= 0x1fffff;
    v = (v | v << 32) & 0x1f00000000ffffULL;
    v = (v | v << 16) & 0x1f0000ff0000ffULL;
    v = (v | v << 8) & 0x100f00f00f00f00fULL;
    v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
    v = (v | v << 2) & 0x1249249249249249ULL;
    return v;
}
}  // namespace

Body build_body(const Case& c) {
    LatticeGenerator lattice(c.geometry, c.discretization);
    std::vector<double> x, y, z;
    lattice.generate(x, y, z);
    const std::int64_t n = static_cast<std::int64_t>(x.size());

    // Morton order over cells of one spacing; ties keep lattice order (stable sort).
    double lo[3] = {x.empty() ? 0 : *std::min_element(x.begin(), x.end()),
                    y.empty() ? 0 : *std::min_element(y.begin(), y.end()),
                    z.empty() ? 0 : *std::min_element(z.begin(), z.end())};
    const double h = c.discretization.spacing;
    std::vector<std::uint64_t> key(n);
    for (std::int64_t i = 0; i < n; ++i) {
        auto cell = [&](double p, double l) { return static_cast<std::uint64_t>(std::llround((p - l) / h)); };
        key[i] = spread_bits(cell(x[i], lo[0])) | spread_bits(cell(y[i], lo[1])) << 1 |
                 spread_bits(cell(z[i], lo[2])) << 2;
    }
    std::vector<std::int64_t> order(n);
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](auto a, auto b) { return key[a] < key[b]; });

    Body body;
    body.reference.resize(3 * n);
    body.volume.assign(n, lattice.particle_volume());
    for (std::int64_t k = 0; k < n; ++k) {
        body.reference[3 * k + 0] = x[order[k]];
        body.reference[3 * k + 1] = y[order[k]];
        body.reference[3 * k + 2] = z[order[k]];
    }
    body.owned = n;
    return body;
}

}  // namespace peridyn::detail
