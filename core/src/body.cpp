#include "body.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "geometry.hpp"

namespace peridyn::detail {

namespace {
std::uint64_t spread_bits(std::uint64_t v) {  // 21 bits -> every other bit
    v &= 0x1fffff;
    v = (v | v << 16) & 0x0000ffff0000ffffULL;
    v = (v | v << 8) & 0x00ff00ff00ff00ffULL;
    v = (v | v << 4) & 0x0f0f0f0f0f0f0f0fULL;
    v = (v | v << 2) & 0x3333333333333333ULL;
    v = (v | v << 1) & 0x5555555555555555ULL;
    return v;
}
}  // namespace

Body build_body(const Case& c) {
    LatticeGenerator lattice(c.geometry, c.discretization);
    std::vector<double> x, y, z;
    lattice.generate(x, y, z);
    const std::int64_t n = static_cast<std::int64_t>(x.size());
    const std::vector<double>* axis[3] = {&x, &y, &z};

    // Lattice cells of one spacing; the pencils run along the axis with the most cells.
    const double h = c.discretization.spacing;
    double lo[3] = {0, 0, 0};
    std::int64_t cells[3] = {1, 1, 1};
    for (int a = 0; a < 3; ++a)
        if (n > 0) {
            const auto [mn, mx] = std::minmax_element(axis[a]->begin(), axis[a]->end());
            lo[a] = *mn;
            cells[a] = std::llround((*mx - *mn) / h) + 1;
        }
    const int along = static_cast<int>(std::max_element(cells, cells + 3) - cells);
    const int across1 = (along + 1) % 3, across2 = (along + 2) % 3;
    std::vector<std::uint64_t> key(n);
    for (std::int64_t i = 0; i < n; ++i) {
        auto cell = [&](int a) {
            return static_cast<std::uint64_t>(std::llround(((*axis[a])[i] - lo[a]) / h)) & 0x1fffff;
        };
        key[i] = (spread_bits(cell(across1)) | spread_bits(cell(across2)) << 1) << 21 | cell(along);
    }
    // Ties (sites closer than a spacing) keep lattice order.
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
    body.pencil_axis = along;
    return body;
}

}  // namespace peridyn::detail
