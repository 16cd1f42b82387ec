#include "decomposition.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <map>
#include <numeric>
#include <stdexcept>
#include <string>

namespace peridyn::detail {

namespace {

// Recursive coordinate bisection of idx[b, e) over ranks [rank_lo, rank_lo + ranks).
// Each cut is across the longest extent among the two axes across the pencils, so that a
// rank keeps whole pencils and its bond slots are as full as one process's; it cuts the
// pencils only where their own axis is more than twice as long. (Cutting the pencils of a
// 60^3 block in half took its 2 ranks from 1.31 to 1.48 bytes per bond.)
void bisect(const std::vector<double>& X, std::vector<std::int64_t>& idx, std::int64_t b,
            std::int64_t e, int rank_lo, int ranks, double plane_tolerance, int pencil_axis,
            std::vector<int>& owner) {
    if (ranks == 1) {
        for (std::int64_t k = b; k < e; ++k) owner[idx[k]] = rank_lo;
        return;
    }
    double lo[3], hi[3];
    for (int a = 0; a < 3; ++a) lo[a] = hi[a] = X[3 * idx[b] + a];
    for (std::int64_t k = b; k < e; ++k)
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], X[3 * idx[k] + a]);
            hi[a] = std::max(hi[a], X[3 * idx[k] + a]);
        }
    int axis = (pencil_axis + 1) % 3;
    if (const int other = (pencil_axis + 2) % 3; hi[other] - lo[other] > hi[axis] - lo[axis])
        axis = other;
    if (hi[pencil_axis] - lo[pencil_axis] > 2 * (hi[axis] - lo[axis])) axis = pencil_axis;
    std::sort(idx.begin() + b, idx.begin() + e, [&](std::int64_t p, std::int64_t q) {
        const double xp = X[3 * p + axis], xq = X[3 * q + axis];
        return xp != xq ? xp < xq : p < q;
    });
    const int left = ranks / 2;
    const std::int64_t n = e - b, target = n * left / ranks;
    // The lattice plane boundary nearest the proportional split, so that a plane is not torn.
    auto boundary = [&](std::int64_t k) {
        return k > 0 && k < n &&
               X[3 * idx[b + k] + axis] - X[3 * idx[b + k - 1] + axis] > plane_tolerance;
    };
    std::int64_t cut = -1;
    for (std::int64_t step = 0; step < n && cut < 0; ++step) {
        if (boundary(target - step))
            cut = target - step;
        else if (boundary(target + step))
            cut = target + step;
    }
    if (cut < 0) cut = std::clamp<std::int64_t>(target, 1, n - 1);
    bisect(X, idx, b, b + cut, rank_lo, left, plane_tolerance, pencil_axis, owner);
    bisect(X, idx, b + cut, e, rank_lo + left, ranks - left, plane_tolerance, pencil_axis, owner);
}

}  // namespace

Domain decompose(const Case& c) {
    Domain d;
    if (!d.comm.distributed()) {
        d.local_body = build_body(c);
        d.global_particles = d.owned = d.local_body.size();
        return d;
    }
    const int ranks = d.comm.size(), me = d.comm.rank();
    const Body g = build_body(c);
    const std::int64_t n = g.size();
    if (n < ranks)
        throw std::invalid_argument("the body has " + std::to_string(n) +
                                    " particles, fewer than the " + std::to_string(ranks) +
                                    " ranks");
    const double h = c.discretization.spacing;
    std::vector<int> owner(n, 0);
    {
        std::vector<std::int64_t> idx(n);
        std::iota(idx.begin(), idx.end(), 0);
        bisect(g.reference, idx, 0, n, 0, ranks, 1e-6 * h, g.pencil_axis, owner);
    }

    // Ghosts: particles of other ranks within R of an owned one, found with cells of edge >= R.
    const double D = c.discretization.horizon * (1 + 1e-6);
    const double R = D * (c.material.model == Material::Model::lps ? 2 : 1);
    const double D2 = D * D, R2 = R * R;
    double lo[3], hi[3];
    for (int a = 0; a < 3; ++a) lo[a] = hi[a] = g.reference[a];
    for (std::int64_t i = 0; i < n; ++i)
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], g.reference[3 * i + a]);
            hi[a] = std::max(hi[a], g.reference[3 * i + a]);
        }
    const double inv_cell = 1.0 / (R * (1 + 1e-6));
    std::int64_t dims[3];
    for (int a = 0; a < 3; ++a)
        dims[a] = std::max<std::int64_t>(1, std::int64_t((hi[a] - lo[a]) * inv_cell) + 1);
    auto cell_coord = [&](std::int64_t i, int a) {
        return std::clamp<std::int64_t>(std::int64_t((g.reference[3 * i + a] - lo[a]) * inv_cell),
                                        0, dims[a] - 1);
    };
    const std::int64_t ncells = dims[0] * dims[1] * dims[2];
    std::vector<std::int64_t> cell(n), start(ncells + 1, 0);
    std::vector<unsigned char> only_mine(ncells, 1);
    for (std::int64_t i = 0; i < n; ++i) {
        cell[i] = (cell_coord(i, 2) * dims[1] + cell_coord(i, 1)) * dims[0] + cell_coord(i, 0);
        ++start[cell[i] + 1];
        if (owner[i] != me) only_mine[cell[i]] = 0;
    }
    for (std::int64_t k = 0; k < ncells; ++k) start[k + 1] += start[k];
    std::vector<std::int64_t> items(n), fill(start.begin(), start.end() - 1);
    for (std::int64_t i = 0; i < n; ++i) items[fill[cell[i]]++] = i;

    std::vector<unsigned char> level(n, 0);  // 1: inner ghost, 2: outer ghost
    std::vector<std::vector<std::int64_t>> send(ranks);
    for (std::int64_t p = 0; p < n; ++p) {
        if (owner[p] != me) continue;
        const std::int64_t cp[3] = {cell_coord(p, 0), cell_coord(p, 1), cell_coord(p, 2)};
        std::int64_t near[27];
        int count = 0;
        bool foreign = false;
        for (std::int64_t dz = -1; dz <= 1; ++dz)
            for (std::int64_t dy = -1; dy <= 1; ++dy)
                for (std::int64_t dx = -1; dx <= 1; ++dx) {
                    const std::int64_t x = cp[0] + dx, y = cp[1] + dy, z = cp[2] + dz;
                    if (x < 0 || y < 0 || z < 0 || x >= dims[0] || y >= dims[1] || z >= dims[2])
                        continue;
                    near[count] = (z * dims[1] + y) * dims[0] + x;
                    foreign |= !only_mine[near[count++]];
                }
        if (!foreign) continue;
        for (int k = 0; k < count; ++k)
            for (std::int64_t t = start[near[k]]; t < start[near[k] + 1]; ++t) {
                const std::int64_t q = items[t];
                const int r = owner[q];
                if (r == me) continue;
                // The same operations on both ranks of the pair, so the lists match.
                double d2 = 0;
                for (int a = 0; a < 3; ++a) {
                    const double e = g.reference[3 * q + a] - g.reference[3 * p + a];
                    d2 += e * e;
                }
                if (d2 > R2) continue;
                if (send[r].empty() || send[r].back() != p) send[r].push_back(p);
                const unsigned char l = d2 <= D2 ? 1 : 2;
                level[q] = level[q] == 0 ? l : std::min(level[q], l);
            }
    }

    // Local order: the global order of the owned particles and ghosts.
    std::vector<std::int32_t> local(n, -1);
    for (std::int64_t i = 0; i < n; ++i)
        if (owner[i] == me || level[i]) {
            local[i] = static_cast<std::int32_t>(d.global_id.size());
            d.global_id.push_back(i);
            d.level.push_back(owner[i] == me ? 0 : level[i]);
            if (owner[i] == me)
                ++d.owned;
            else
                d.ghosts.push_back(local[i]);
        }
    if (d.global_id.size() > std::size_t(1) << 31)
        throw std::length_error("a rank's local body exceeds 2^31 particles");
    std::vector<std::vector<std::int32_t>> recv(ranks);
    for (std::int64_t i = 0; i < n; ++i)
        if (level[i]) recv[owner[i]].push_back(local[i]);
    for (int r = 0; r < ranks; ++r) {
        if (send[r].empty() && recv[r].empty()) continue;
        Domain::Neighbour nb{r, {}, std::move(recv[r])};
        for (std::int64_t p : send[r]) nb.send.push_back(local[p]);
        d.neighbours.push_back(std::move(nb));
    }

    const std::int64_t m = static_cast<std::int64_t>(d.global_id.size());
    d.local_body.reference.resize(3 * m);
    d.local_body.volume.resize(m);
    for (std::int64_t k = 0; k < m; ++k) {
        const std::int64_t i = d.global_id[k];
        for (int a = 0; a < 3; ++a) d.local_body.reference[3 * k + a] = g.reference[3 * i + a];
        d.local_body.volume[k] = g.volume[i];
    }
    d.local_body.owned = d.owned;
    d.global_particles = n;
    std::vector<std::int64_t> mine;
    for (std::int64_t k = 0; k < m; ++k)
        if (d.level[k] == 0) mine.push_back(d.global_id[k]);
    d.root_order = d.comm.gather(mine);
    return d;
}

void Domain::exchange(double* data, int width) const {
    if (!distributed()) return;
    std::vector<int> peers;
    auto& out = exchange_out;
    auto& in = exchange_in;
    out.resize(neighbours.size());
    in.resize(neighbours.size());
    for (std::size_t k = 0; k < neighbours.size(); ++k) {
        const auto& nb = neighbours[k];
        peers.push_back(nb.rank);
        out[k].resize(nb.send.size() * width);
        in[k].resize(nb.recv.size() * width);
        for (std::size_t t = 0; t < nb.send.size(); ++t)
            for (int w = 0; w < width; ++w)
                out[k][t * width + w] = data[std::int64_t(nb.send[t]) * width + w];
    }
    comm.exchange(peers, out, in);
    for (std::size_t k = 0; k < neighbours.size(); ++k) {
        const auto& nb = neighbours[k];
        for (std::size_t t = 0; t < nb.recv.size(); ++t)
            for (int w = 0; w < width; ++w)
                data[std::int64_t(nb.recv[t]) * width + w] = in[k][t * width + w];
    }
}

std::vector<double> Domain::gather(const double* values, int width) const {
    if (!distributed()) return std::vector<double>(values, values + owned * width);
    std::vector<double> mine;
    mine.reserve(owned * width);
    for (std::size_t k = 0; k < level.size(); ++k)
        if (level[k] == 0) mine.insert(mine.end(), values + k * width, values + (k + 1) * width);
    const auto all = comm.gather(mine);
    if (comm.rank() != 0) return {};
    std::vector<double> out(global_particles * width);
    for (std::size_t k = 0; k < root_order.size(); ++k)
        for (int w = 0; w < width; ++w) out[root_order[k] * width + w] = all[k * width + w];
    return out;
}

std::int64_t Domain::ghost_values_sent() const {
    std::int64_t s = 0;
    for (const auto& nb : neighbours) s += static_cast<std::int64_t>(nb.send.size());
    return s;
}

void drop_bonds_between(BondFamily& bf, const std::vector<std::uint8_t>& level, int from) {
    constexpr int L = BondFamily::lanes;
    const std::int64_t groups = bf.group_count();
    BigVector<std::int32_t> offset;
    BigVector<std::uint32_t> klass;
    BigVector<std::uint8_t> mask, intact;
    std::vector<std::int64_t> group_slot(groups + 1, 0);
    std::int64_t bonds = 0;
    for (std::int64_t g = 0; g < groups; ++g) {
        for (std::int64_t s = bf.group_slot[g]; s < bf.group_slot[g + 1]; ++s) {
            unsigned m = bf.mask[s];
            for (int l = 0; l < L; ++l) {
                const std::int64_t i = L * g + l;
                if ((m >> l & 1u) && level[i] >= from && level[i + bf.offset[s]] >= from)
                    m &= ~(1u << l);
            }
            if (!m) continue;
            offset.push_back(bf.offset[s]);
            klass.push_back(bf.klass[s]);
            mask.push_back(static_cast<std::uint8_t>(m));
            intact.push_back(static_cast<std::uint8_t>(bf.intact_bits[s] & m));
            bonds += std::popcount(m);
        }
        group_slot[g + 1] = static_cast<std::int64_t>(offset.size());
    }
    bf.offset.swap(offset);
    bf.klass.swap(klass);
    bf.mask.swap(mask);
    bf.intact_bits.swap(intact);
    bf.group_slot.swap(group_slot);
    bf.bonds = bonds;
}

void canonical_classes(BondFamily& bf, const Comm& comm) {
    constexpr int W = 9;  // key (3), length0, volume fraction, influence, n2 (3)
    std::vector<double> mine;
    for (std::size_t k = 0; k < bf.classes.size(); ++k) {
        const auto& key = bf.class_keys[k];
        const auto& c = bf.classes[k];
        for (double v : {double(key[0]), double(key[1]), double(key[2]), c.length0, c.volume_fraction,
                         c.influence, c.n2[0], c.n2[1], c.n2[2]})
            mine.push_back(v);
    }
    const auto all = comm.all_gather(mine);
    std::map<std::array<double, 3>, std::array<double, 6>> best;
    for (std::size_t at = 0; at + W <= all.size(); at += W) {
        const std::array<double, 3> key{all[at], all[at + 1], all[at + 2]};
        std::array<double, 6> v;
        std::copy(all.begin() + at + 3, all.begin() + at + W, v.begin());
        const auto [it, added] = best.try_emplace(key, v);
        if (!added && v < it->second) it->second = v;
    }
    for (std::size_t k = 0; k < bf.classes.size(); ++k) {
        const auto& key = bf.class_keys[k];
        const auto& v = best.at({double(key[0]), double(key[1]), double(key[2])});
        auto& c = bf.classes[k];
        c.length0 = v[0], c.volume_fraction = v[1], c.influence = v[2];
        c.n2[0] = v[3], c.n2[1] = v[4], c.n2[2] = v[5];
    }
}

BondFamily build_local_family(const Body& body, const Case& c, int threads, const Domain& d) {
    BondFamily bf = build_bond_family(body, c, threads);
    if (!d.distributed()) return bf;
    drop_bonds_between(bf, d.level, c.material.model == Material::Model::lps ? 2 : 1);
    canonical_classes(bf, d.comm);
    return bf;
}

}  // namespace peridyn::detail
