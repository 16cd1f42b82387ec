#include "jobs/retention.hpp"

#include <ctime>
#include <filesystem>
#include <iostream>

#include "executors/executor.hpp"
#include "jobs/job_folder.hpp"

namespace peridyn::server {

std::chrono::system_clock::time_point days_before(std::chrono::system_clock::time_point now,
                                                  double days) {
    return now - std::chrono::duration_cast<std::chrono::system_clock::duration>(
                     std::chrono::duration<double>(days * 86400.0));
}

std::string iso8601(std::chrono::system_clock::time_point t) {
    const auto ms =
        std::chrono::duration_cast<std::chrono::milliseconds>(t.time_since_epoch()).count();
    const std::time_t seconds = static_cast<std::time_t>(ms / 1000);
    std::tm tm{};
    gmtime_r(&seconds, &tm);
    char buf[40];
    std::size_t n = std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
    std::snprintf(buf + n, sizeof buf - n, ".%03dZ", static_cast<int>(ms % 1000));
    return buf;
}

std::optional<std::chrono::system_clock::time_point> parse_iso8601(const std::string& text) {
    std::tm tm{};
    const char* end = strptime(text.c_str(), "%Y-%m-%dT%H:%M:%S", &tm);
    if (!end) return std::nullopt;
    int ms = 0;
    if (*end == '.') {
        char* after = nullptr;
        const long fraction = std::strtol(end + 1, &after, 10);
        const auto digits = after - (end + 1);
        if (digits < 1 || digits > 3) return std::nullopt;
        ms = static_cast<int>(fraction * (digits == 1 ? 100 : digits == 2 ? 10 : 1));
        end = after;
    }
    if (*end == 'Z') ++end;
    if (*end != '\0') return std::nullopt;
    const std::time_t seconds = timegm(&tm);
    return std::chrono::system_clock::from_time_t(seconds) + std::chrono::milliseconds(ms);
}

PruneReport prune_finished_jobs(Store& store, const ServerConfig& config,
                                std::chrono::system_clock::time_point cutoff) {
    PruneReport report;
    report.file_bytes_before = store.file_bytes();
    const std::string before = iso8601(cutoff);
    // In batches, each job in its own transaction: writers wait for one job at most.
    for (;;) {
        const auto ids = store.prunable_jobs(before, 100);
        if (ids.empty()) break;
        std::int64_t pruned_now = 0;
        for (const auto id : ids) {
            const auto job = store.get_job(id);
            if (!job || !store.prune_job(id)) continue;
            ++pruned_now;
            ++report.jobs;
            const auto after = store.get_job(id);
            if (after)
                report.database_bytes_dropped += job->usage.database() - after->usage.database();
            const auto folder = job_folder(config, id);
            if (std::filesystem::exists(folder)) {
                report.folder_bytes_dropped += prune_job_folder(folder);
                store.set_folder_bytes(id, folder_bytes(folder));
            }
        }
        if (pruned_now == 0) break;  // each was pinned or deleted meanwhile
    }
    if (report.jobs > 0) store.incremental_vacuum();
    report.file_bytes_after = store.file_bytes();
    return report;
}

}  // namespace peridyn::server
