// The body split over MPI ranks. Each rank owns a spatially compact set of
// particles, found by recursive coordinate bisection: the particles are cut in
// two across the longest extent of their bounding box, in proportion to the
// ranks on each side, at a lattice plane, and each half again until every rank
// has one part. For the study's pencil-shaped specimens the first cuts run
// across the pencil axis (slabs); blocks go on to be cut along the other axes,
// so a part's surface, and with it the ghost layer, shrinks as parts multiply.
//
// A rank's local body is its owned particles and ghost copies of every other
// rank's particle within the ghost radius of one of them, all in the global
// (pencil) order, so that every bond joins its two ends in the same order as
// on one rank and the family builder makes the same decisions (the pre-crack
// test of a bond through a crack's edge depends on the order of its ends).
// Inner ghosts lie within one horizon of an owned particle, outer ghosts
// beyond. The ghost radius is one horizon for pmb. For lps it is two: an inner ghost's
// family is then complete on this rank, so its dilatation is computed locally,
// and the unchanged two-pass kernel needs no exchange between its passes.
// Every bond touching an owned particle is in the local family; a bond between
// two ranks is evaluated on both (one owner and the reaction sent back would
// need a second exchange per step; docs/model.md), and the forces on ghosts
// are discarded.
#pragma once

#include <cstdint>
#include <vector>

#include "bond_family.hpp"
#include "mpi_comm.hpp"
#include "peridyn/case.hpp"

namespace peridyn::detail {

struct Domain {
    Comm comm;
    std::int64_t global_particles = 0;
    std::int64_t owned = 0;  // local particles that are this rank's
    // Per local particle (empty on one rank): 0 owned, 1 inner ghost, 2 outer ghost.
    std::vector<std::uint8_t> level;
    std::vector<std::int64_t> global_id;   // per local particle (empty on one rank)
    std::vector<std::int64_t> root_order;  // rank 0: the global id of each gathered owned particle
    bool owns(std::int64_t i) const { return level.empty() || level[i] == 0; }
    std::vector<std::int32_t> ghosts;  // the local ghosts, ascending (empty on one rank)
    struct Neighbour {
        int rank;
        std::vector<std::int32_t>
            send;  // local owned particles it holds as ghosts (ascending global id)
        std::vector<std::int32_t> recv;  // local ghosts it owns (ascending global id)
    };
    std::vector<Neighbour> neighbours;
    Body local_body;  // moved out by the simulation
    // exchange's buffers, kept between steps (a step's exchange allocated and zeroed them).
    mutable std::vector<std::vector<double>> exchange_out, exchange_in;

    bool distributed() const { return comm.distributed(); }
    // Ghost entries of a per-particle array (width values each) from their owners.
    void exchange(double* data, int width) const;
    // Rank 0: the owned entries of a per-particle array (width values each) of every
    // rank, in global particle order (global_particles x width); other ranks: empty.
    std::vector<double> gather(const double* values, int width) const;
    // Bytes this rank sends per exchange of one double per ghost.
    std::int64_t ghost_values_sent() const;
};

// One rank: the whole body, unchanged. Several: this rank's owned particles and ghosts.
Domain decompose(const Case& c);

// The bond family of the local body: build_bond_family, then on several ranks
// the bonds no owned particle needs dropped (pmb: between two ghosts; lps: between
// two outer ghosts) and the bond classes made identical on every rank (see
// canonical_classes).
BondFamily build_local_family(const Body& body, const Case& c, int threads, const Domain& d);

// Drops the bonds both of whose ends have level >= from; slots left empty go.
void drop_bonds_between(BondFamily& bf, const std::vector<std::uint8_t>& level, int from);

// A class's |xi| (and volume fraction, n_k^2) is taken from the first bond met with its key,
// which differs by round-off from rank to rank. So that a bond evaluated on two ranks
// has the same |xi| on both (and the same break decision: the current length is
// computed from the same exchanged positions by the same operations), every rank
// takes for each key the smallest of all ranks' values.
void canonical_classes(BondFamily& bf, const Comm& comm);

}  // namespace peridyn::detail
