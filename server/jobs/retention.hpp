// Retention: the bulky parts of finished jobs older than a number of days
// (intermediate snapshots, checkpoints, events, the folder's child logs and
// snapshot files) are dropped, keeping the case, the summary, the curve and
// the final state; pinned jobs keep everything. Freed pages go back to the
// file system (incremental vacuum). Used by the server's periodic pass
// (--retain-snapshots-days) and by `peridynd prune`.
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>

#include "config.hpp"
#include "store/store.hpp"

namespace peridyn::server {

struct PruneReport {
    std::int64_t jobs = 0;
    std::int64_t database_bytes_dropped = 0;  // of the jobs' rows (StorageUsage::database)
    std::int64_t folder_bytes_dropped = 0;
    std::int64_t file_bytes_before = 0, file_bytes_after = 0;  // the database file
};

// cutoff: jobs that finished before this instant are pruned.
PruneReport prune_finished_jobs(Store& store, const ServerConfig& config,
                                std::chrono::system_clock::time_point cutoff);

// The instant `days` before `now`.
std::chrono::system_clock::time_point days_before(std::chrono::system_clock::time_point now,
                                                  double days);
// ISO 8601 UTC with milliseconds, as the store writes them.
std::string iso8601(std::chrono::system_clock::time_point t);
// Parses what iso8601 writes (or without milliseconds, or without the Z); nullopt when it is not.
std::optional<std::chrono::system_clock::time_point> parse_iso8601(const std::string& text);

}  // namespace peridyn::server
