// The discretized body: particles in structure-of-arrays form, and the
// bond family of each particle in one flat, contiguous half list.
#pragma once

#include <cstdint>
#include <vector>

#include "big_array.hpp"
#include "peridyn/case.hpp"

namespace peridyn::detail {

// Particles, ordered along a Morton (Z-order) curve so that neighbours in
// space are neighbours in memory. Positions are stored packed (x, y, z per
// particle) because the bond kernel gathers all three at once.
struct Body {
    std::int64_t size() const { return static_cast<std::int64_t>(volume.size()); }
    std::vector<double> reference;  // 3 per particle, m
    std::vector<double> volume;     // m^3
    // The layout is ready for a split into owned particles [0, owned) and
    // ghost copies [owned, size) of a neighbouring domain's particles.
    std::int64_t owned = 0;
};

// Builds the particles of the case (lattice sites inside the shape), in Morton order.
Body build_body(const Case& c);

// Every bond (i, j) with i < j is stored once, in the row of i.
//   row_start[i] .. row_start[i+1]  indexes neighbour[], length0[], weight[]
// weight = partial-volume fraction of V_j (and the surface correction factor),
// set to 0 when the bond breaks; a broken bond never heals.
struct BondFamily {
    std::vector<std::int64_t> row_start;  // size N+1
    BigVector<std::int32_t> neighbour;  // j, 4 B per bond
    BigVector<double> length0;          // |xi|, 8 B per bond
    BigVector<float> weight;            // 4 B per bond
    std::vector<std::int32_t> initial_bonds;  // per particle, both directions
    std::vector<double> initial_weighted_volume;  // per particle: sum_j w V_j over initial bonds
    std::int64_t bond_count() const { return static_cast<std::int64_t>(neighbour.size()); }
    static constexpr int bytes_per_bond = sizeof(std::int32_t) + sizeof(double) + sizeof(float);
    double neighbor_search_s = 0;
};

// Neighbour search with a cell list of cell size delta: O(N). Bonds that
// cross a pre-crack (or the SCB notch plane) are never created.
// threads <= 0: OpenMP's default.
BondFamily build_bond_family(const Body& body, const Case& c, int threads = 0);

// Counts the bonds build_bond_family would create, without storing them, and
// the largest per-particle stiffness sum_j (c/|xi|) V_j w (for the stable step).
struct FamilyCount {
    std::int64_t bonds = 0;
    double max_stiffness_sum = 0;
};
FamilyCount count_bonds(const Body& body, const Case& c, double micromodulus);

double partial_volume_fraction(double r, double delta, double h);

// Parallelograms whose crossing bonds are removed: the case's precracks plus
// the SCB notch when its width is zero.
std::vector<Precrack> effective_precracks(const Case& c);

// Does the segment p -> q cross the parallelogram?
bool segment_crosses(const Precrack& crack, const double* p, const double* q);

}  // namespace peridyn::detail
