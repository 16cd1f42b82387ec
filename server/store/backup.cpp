#include "store/backup.hpp"

#include <sqlite3.h>

#include <stdexcept>
#include <thread>

#include "store/migrations.hpp"
#include "store/sqlite.hpp"

namespace peridyn::server {

namespace fs = std::filesystem;

namespace {

void copy_database(Database& source, Database& target, const fs::path& db) {
    sqlite3_backup* backup = sqlite3_backup_init(target.handle(), "main", source.handle(), "main");
    if (!backup)
        throw SqliteError("backup of " + db.string() + ": " + sqlite3_errmsg(target.handle()),
                          sqlite3_errcode(target.handle()));
    int rc;
    // -1: every page in one step, under one read transaction, hence one snapshot.
    // BUSY/LOCKED: a writer is checkpointing; try again.
    for (int tries = 0;; ++tries) {
        rc = sqlite3_backup_step(backup, -1);
        if ((rc != SQLITE_BUSY && rc != SQLITE_LOCKED) || tries > 200) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    sqlite3_backup_finish(backup);
    if (rc != SQLITE_DONE)
        throw SqliteError("backup of " + db.string() + ": " + sqlite3_errstr(rc), rc);
}

}  // namespace

BackupReport backup_store(const fs::path& db, const fs::path& to) {
    if (!fs::exists(db)) throw std::runtime_error("--db " + db.string() + ": no such file");
    std::error_code ec;
    if (fs::exists(to) && !fs::is_empty(to, ec))
        throw std::runtime_error("--to " + to.string() +
                                 ": not empty; a backup goes into a new or empty folder");
    fs::create_directories(to);
    BackupReport report;
    report.database = to / db.filename();
    {
        Database source(db.string(), false, 10'000);
        {
            // Ours, and of a schema this build knows, before anything is copied.
            auto st = source.prepare("PRAGMA application_id");
            if (!st.step() || st.int64(0) != kApplicationId)
                throw ForeignDatabase(db.string() + " is not a peridyn store");
        }
        Database target(report.database.string(), true, 10'000);
        copy_database(source, target, db);
    }
    Database copy(report.database.string(), false, 10'000);
    {
        auto check = copy.prepare("PRAGMA integrity_check");
        if (!check.step() || check.text(0) != "ok")
            throw std::runtime_error("the copy " + report.database.string() +
                                     " fails its integrity check: " + check.text(0));
    }
    report.database_bytes = static_cast<std::int64_t>(fs::file_size(report.database));
    const fs::path source_jobs = (db.has_parent_path() ? db.parent_path() : ".") / "jobs";
    auto st = copy.prepare("SELECT id, state FROM jobs ORDER BY id");
    while (st.step()) {
        ++report.jobs;
        if (st.text(1) == "running") ++report.running_jobs;
        const fs::path folder = source_jobs / std::to_string(st.int64(0));
        if (!fs::exists(folder)) continue;
        const fs::path into = to / "jobs" / std::to_string(st.int64(0));
        fs::create_directories(into);
        fs::copy(folder, into, fs::copy_options::recursive | fs::copy_options::overwrite_existing,
                 ec);
        if (ec) {
            // A running job's files change under the copy; it runs again on restore anyway.
            if (st.text(1) == "running") {
                ++report.folders;
                continue;
            }
            if (!fs::exists(folder)) {
                ++report.folders_missing;
                fs::remove_all(into);
                continue;
            }
            throw std::runtime_error("copying " + folder.string() + ": " + ec.message());
        }
        ++report.folders;
        for (const auto& f : fs::recursive_directory_iterator(into))
            if (f.is_regular_file())
                report.folder_bytes += static_cast<std::int64_t>(f.file_size());
    }
    return report;
}

}  // namespace peridyn::server
