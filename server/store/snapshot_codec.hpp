// The compact binary form of a damage snapshot and of a job's reference body,
// as stored in SQLite and served to clients (application/octet-stream).
//
// Snapshot, little-endian:
//   "PDSNAP01" | u64 particles | i64 step | f64 time_s | i32 stage_index | u32 0
//   | f32 damage[particles] | f32 displacement_xyz[3 * particles]
// Body: "PDBODY01" | u64 particles | f64 xyz[3 * particles] (interleaved)
#pragma once

#include <cstddef>
#include <optional>
#include <span>
#include <vector>

#include "peridyn/run_observer.hpp"
#include "peridyn/simulation.hpp"

namespace peridyn::server {

std::vector<std::byte> encode_snapshot(const DamageSnapshot& snapshot);
std::optional<DamageSnapshot> decode_snapshot(std::span<const std::byte> blob);

std::vector<std::byte> encode_body(const ParticleState& state);

struct BodyPositions {
    std::vector<double> x, y, z;
};
std::optional<BodyPositions> decode_body(std::span<const std::byte> blob);

}  // namespace peridyn::server
