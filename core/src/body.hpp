// The discretized body: particles in structure-of-arrays form, and the
// bond family of each particle in one flat, contiguous half list.
#pragma once

#include <cstdint>
#include <vector>

#include "big_array.hpp"
#include "peridyn/case.hpp"

namespace peridyn::detail {

// Particles, ordered in pencils: lines of lattice sites along the body's
// longest axis, consecutive in memory, and the pencils along a Morton
// (Z-order) curve over the other two axes. Partners of consecutive particles
// then sit at the same index offsets (the bond family's slots), and pencils
// near in space are near in memory.
struct Body {
    std::int64_t size() const { return static_cast<std::int64_t>(volume.size()); }
    std::vector<double> reference;  // 3 per particle, m
    std::vector<double> volume;     // m^3
    // The layout is ready for a split into owned particles [0, owned) and
    // ghost copies [owned, size) of a neighbouring domain's particles.
    std::int64_t owned = 0;
};

// Builds the particles of the case (lattice sites inside the shape), in pencil order.
Body build_body(const Case& c);

// Every bond (i, j) with i < j is stored once, in the row of i, in SELL-8
// form: particles are taken in groups of eight consecutive indices, and a
// group's bonds sit in slots. Slot s of group g holds one index offset
// d = offset[s] > 0 for all eight lanes: lane l is the bond
// (8 g + l, 8 g + l + d) when bit l of mask[s] is set, and is empty
// otherwise. The bond kernel thus loads the eight partners' positions and
// updates their forces as contiguous vectors, with no gathers. Bond
// b = 8 s + l indexes length0[] and weight[]; an empty lane has weight 0
// and length 1. weight = partial-volume fraction of V_j (and the surface
// correction factor), set to 0 when the bond breaks; a broken bond never heals.
struct BondFamily {
    static constexpr int lanes = 8;
    std::vector<std::int64_t> group_slot;  // size ceil(N / 8) + 1: slots of group g
    BigVector<std::int32_t> offset;        // d per slot
    BigVector<std::uint8_t> mask;          // per slot: lanes that hold a bond
    BigVector<double> length0;             // |xi|, 8 per slot
    BigVector<float> weight;               // 8 per slot
    std::vector<std::int32_t> initial_bonds;  // per particle, both directions
    std::vector<double> initial_weighted_volume;  // per particle: sum_j w V_j over initial bonds
    std::int64_t bonds = 0;                // bonds stored (empty lanes not counted)
    double neighbor_search_s = 0;

    // For size estimates before the family exists: 12.6 B per filled lane
    // and about 5 % empty lanes in lattice bodies.
    static constexpr double estimated_bytes_per_bond = 13.2;
    std::int64_t bond_count() const { return bonds; }
    std::int64_t slot_count() const { return static_cast<std::int64_t>(offset.size()); }
    std::int64_t group_count() const { return static_cast<std::int64_t>(group_slot.size()) - 1; }
    // Bytes of bond storage per bond, empty lanes included: 8 + 4 per lane
    // plus 4 + 1 per slot, divided by the bonds that fill them.
    double bytes_per_bond() const {
        return bonds ? double(slot_count()) * (lanes * (sizeof(double) + sizeof(float)) +
                                               sizeof(std::int32_t) + sizeof(std::uint8_t)) /
                           double(bonds)
                     : 0.0;
    }
    // Bond b's state, for code outside the kernel (which reads the arrays directly).
    bool intact(std::int64_t b) const { return weight[b] != 0.0f; }
    void break_bond(std::int64_t b) { weight[b] = 0.0f; }
    double length0_of(std::int64_t b) const { return length0[b]; }  // |xi|, m
    // The factor multiplying V_j in the force density of bond (i, j) on i:
    // partial-volume fraction x surface correction; 0 when broken.
    double weight_of(std::int64_t b, std::int64_t /*i*/, std::int64_t /*j*/) const { return weight[b]; }
    // Calls f(b, j) for each bond (i, j) stored in row i (j > i), in slot order.
    template <class F>
    void for_each_in_row(std::int64_t i, F&& f) const {
        const std::int64_t g = i / lanes;
        const int l = static_cast<int>(i % lanes);
        for (std::int64_t s = group_slot[g]; s < group_slot[g + 1]; ++s)
            if (mask[s] >> l & 1u) f(lanes * s + l, static_cast<std::int32_t>(i + offset[s]));
    }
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
