// The file system that holds the store and the job folders. A write that
// fails for want of space (SQLITE_FULL, ENOSPC) marks the disk full: the
// running job stops with a reason saying so, new work is refused (507), and
// reads go on. A reserve file set aside at start-up is released at that
// moment, so that the stopped job's end can still be recorded; once free
// space is back above the floor, the reserve is set aside again and new work
// is accepted, without a restart.
#pragma once

#include <cstdint>
#include <filesystem>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>

namespace peridyn::server {

class SqliteError;

// A write failed because the disk is full; what() says so and names the write.
struct DiskFull : std::runtime_error {
    using std::runtime_error::runtime_error;
};

// SQLITE_FULL, or an I/O error whose cause was ENOSPC.
bool is_disk_full(const SqliteError& e);

class DiskSpace {
public:
    // dir: the store's folder. min_free_bytes: below this much free space new
    // work is refused. reserve_bytes: the size of the reserve file (0: none).
    DiskSpace(std::filesystem::path dir, std::int64_t min_free_bytes, std::int64_t reserve_bytes);

    struct Status {
        bool full = false;
        std::int64_t free_bytes = 0;
        std::int64_t min_free_bytes = 0;
        std::string reason;  // when full: why, for an error a person can act on
    };
    // Whether new work may be accepted now. Clears a full mark, and sets the
    // reserve aside again, once free space is above the floor again.
    Status check();
    // A write failed for want of space: marks the disk full and releases the
    // reserve. Returns the text of a DiskFull for `what` (e.g. "storing a snapshot").
    std::string report_full(const std::string& what, const std::string& cause);
    bool marked_full() const;

    // Bytes the file system lets an unprivileged writer use (statvfs f_bavail).
    std::int64_t free_bytes() const;
    const std::filesystem::path& dir() const { return dir_; }
    std::filesystem::path reserve_path() const { return dir_ / "peridyn.reserve"; }

private:
    void set_reserve_aside();

    std::filesystem::path dir_;
    std::int64_t min_free_bytes_;
    std::int64_t reserve_bytes_;
    mutable std::mutex mutex_;
    bool full_ = false;
    std::string reason_;
};

}  // namespace peridyn::server
