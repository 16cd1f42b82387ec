#include "store/disk_space.hpp"

#include <fcntl.h>
#include <sqlite3.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cerrno>
#include <iostream>

#include "store/sqlite.hpp"

namespace peridyn::server {

namespace fs = std::filesystem;

bool is_disk_full(const SqliteError& e) {
    const int primary = e.code() & 0xff;
    return primary == SQLITE_FULL || (primary == SQLITE_IOERR && e.system_errno() == ENOSPC);
}

DiskSpace::DiskSpace(fs::path dir, std::int64_t min_free_bytes, std::int64_t reserve_bytes)
    : dir_(std::move(dir)),
      min_free_bytes_(std::max<std::int64_t>(0, min_free_bytes)),
      reserve_bytes_(std::max<std::int64_t>(0, reserve_bytes)) {
    std::lock_guard lock(mutex_);
    set_reserve_aside();
}

std::int64_t DiskSpace::free_bytes() const {
    struct statvfs s {};
    if (statvfs(dir_.c_str(), &s) != 0) return -1;
    return static_cast<std::int64_t>(s.f_bavail) * static_cast<std::int64_t>(s.f_frsize);
}

void DiskSpace::set_reserve_aside() {
    if (reserve_bytes_ == 0) return;
    std::error_code ec;
    if (fs::exists(reserve_path(), ec) &&
        static_cast<std::int64_t>(fs::file_size(reserve_path(), ec)) >= reserve_bytes_)
        return;
    const int fd = ::open(reserve_path().c_str(), O_WRONLY | O_CREAT | O_CLOEXEC, 0600);
    if (fd < 0) return;
    // Blocks really allocated (not a sparse file), so releasing them frees space.
    const int rc = posix_fallocate(fd, 0, reserve_bytes_);
    ::close(fd);
    if (rc != 0) fs::remove(reserve_path(), ec);
}

DiskSpace::Status DiskSpace::check() {
    Status status;
    status.free_bytes = free_bytes();
    status.min_free_bytes = min_free_bytes_;
    std::lock_guard lock(mutex_);
    if (full_) {
        // Space is back once there is room for the reserve and the floor both.
        if (status.free_bytes > min_free_bytes_ + reserve_bytes_) {
            full_ = false;
            reason_.clear();
            set_reserve_aside();
            std::cerr << "peridynd: disk space is back (" << status.free_bytes << " bytes free in "
                      << dir_.string() << "); accepting new work again" << std::endl;
            status.free_bytes = free_bytes();
        } else {
            status.full = true;
            status.reason = reason_ + "; " + std::to_string(status.free_bytes) +
                            " bytes free now in " + dir_.string();
            return status;
        }
    }
    if (status.free_bytes >= 0 && status.free_bytes < min_free_bytes_) {
        status.full = true;
        status.reason = "the disk holding the store (" + dir_.string() + ") has " +
                        std::to_string(status.free_bytes) + " bytes free, below the " +
                        std::to_string(min_free_bytes_) + " bytes kept free (--min-free-mb)";
    }
    return status;
}

std::string DiskSpace::report_full(const std::string& what, const std::string& cause) {
    std::lock_guard lock(mutex_);
    const std::string text = "the disk holding the store (" + dir_.string() + ") is full: " + what +
                             " failed (" + cause + ")";
    if (!full_) {
        full_ = true;
        reason_ = text;
        std::error_code ec;
        const bool released = fs::remove(reserve_path(), ec);
        std::cerr << "peridynd: " << text << "; new work refused until space is freed"
                  << (released ? ", the reserve released to record the end of running jobs" : "")
                  << std::endl;
    }
    return text;
}

bool DiskSpace::marked_full() const {
    std::lock_guard lock(mutex_);
    return full_;
}

}  // namespace peridyn::server
