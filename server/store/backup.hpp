// An online backup of a store and its job folders, taken while the server
// runs and jobs write. The database is copied with SQLite's backup API in one
// step, so the copy is one consistent snapshot (a WAL reader: writers go on).
// The folders copied are those of the jobs recorded in that snapshot: a
// finished job's folder no longer changes, so its copy matches its rows; a
// job running at the snapshot is 'running' in the copy, and a server started
// on the copy re-queues it to run again from its stored checkpoint (or from
// the start), which rewrites its folder. Jobs created after the snapshot are
// not in the copy, and their folders are not copied.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

namespace peridyn::server {

struct BackupReport {
    std::filesystem::path database;  // the copy
    std::int64_t database_bytes = 0;
    std::int64_t jobs = 0, running_jobs = 0;
    std::int64_t folders = 0, folder_bytes = 0;
    std::int64_t folders_missing = 0;  // deleted with their job between the snapshot and the copy
};

// to: a folder that does not exist or is empty; gets <db file name> and jobs/<id>/.
// Throws std::runtime_error (or SqliteError) naming what failed.
BackupReport backup_store(const std::filesystem::path& db, const std::filesystem::path& to);

}  // namespace peridyn::server
