// Whether two regions are still joined by a chain of intact bonds (a stage's
// end_on_separation): connected components by union-find on one rank, and
// their labels propagated through the ghosts on several.
#include <algorithm>
#include <limits>

#include "simulation_impl.hpp"

namespace peridyn::detail {

// Each local particle's component of intact bonds, named by its least member (union-find).
std::vector<std::int32_t> SimulationState::intact_components() const {
    const std::int64_t n = body.size();
    std::vector<std::int32_t> parent(n);
    for (std::int64_t i = 0; i < n; ++i) parent[i] = static_cast<std::int32_t>(i);
    auto root = [&](std::int32_t i) {
        while (parent[i] != i) i = parent[i] = parent[parent[i]];
        return i;
    };
    for (std::int64_t i = 0; i < n; ++i)
        bonds.for_each_in_row(i, [&](std::int64_t k, std::int32_t j) {
            if (!bonds.intact(k)) return;
            const std::int32_t ri = root(static_cast<std::int32_t>(i)), rj = root(j);
            if (ri != rj) parent[std::max(ri, rj)] = std::min(ri, rj);
        });
    for (std::int64_t i = 0; i < n; ++i) parent[i] = root(static_cast<std::int32_t>(i));
    return parent;
}

bool SimulationState::regions_separated(const std::string& a, const std::string& b) const {
    if (domain.distributed()) return regions_separated_on_ranks(a, b);
    const std::int64_t n = body.size();
    const auto root = intact_components();
    std::vector<unsigned char> in_a(n, 0);
    for (std::int32_t i : regions.at(a)) in_a[root[i]] = 1;
    for (std::int32_t j : regions.at(b))
        if (in_a[root[j]]) return false;
    return true;
}

// Components over ranks: each local component of intact bonds takes the least
// global particle id among its members' labels, ghosts take their owners' labels,
// until no label falls on any rank; then the regions' labels are compared.
bool SimulationState::regions_separated_on_ranks(const std::string& a, const std::string& b) const {
    const std::int64_t n = body.size();
    const auto root = intact_components();
    std::vector<double> label(n), least(n);  // global ids (< 2^53: exact in double)
    for (std::int64_t i = 0; i < n; ++i) label[i] = double(domain.global_id[i]);
    for (;;) {
        domain.exchange(label.data(), 1);
        std::fill(least.begin(), least.end(), std::numeric_limits<double>::infinity());
        for (std::int64_t i = 0; i < n; ++i) {
            const auto r = root[i];
            least[r] = std::min(least[r], label[i]);
        }
        bool fell = false;
        for (std::int64_t i = 0; i < n; ++i) {
            const double v = least[root[i]];
            if (v < label[i]) label[i] = v, fell = true;
        }
        if (!domain.comm.any(fell)) break;
    }
    std::vector<double> in_a;
    for (std::int32_t i : regions.at(a))
        if (domain.owns(i)) in_a.push_back(label[i]);
    auto all_a = domain.comm.all_gather(in_a);
    std::sort(all_a.begin(), all_a.end());
    bool joined = false;
    for (std::int32_t j : regions.at(b))
        if (domain.owns(j) && std::binary_search(all_a.begin(), all_a.end(), label[j]))
            joined = true;
    return !domain.comm.any(joined);
}

}  // namespace peridyn::detail
