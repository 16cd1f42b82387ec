// The discretized body: particles in structure-of-arrays form, in pencil order
// (their bonds: bond_family.hpp).
#pragma once

#include <cstdint>
#include <vector>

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
    int pencil_axis = 0;  // the axis the pencils run along (0 x, 1 y, 2 z)
};

// Builds the particles of the case (lattice sites inside the shape), in pencil order.
Body build_body(const Case& c);

}  // namespace peridyn::detail
