#include "store/migrations.hpp"

#include <algorithm>
#include <array>
#include <iostream>
#include <span>
#include <string_view>
#include <vector>

namespace peridyn::server {

namespace {

struct Migration {
    int version;
    std::string_view description;
    std::string_view sql;
};

// Append only. A released migration is never edited: add the next one.
constexpr std::array kMigrations{
    Migration{1, "users and hashed bearer tokens", R"sql(
CREATE TABLE users(
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL UNIQUE,
  is_admin INTEGER NOT NULL DEFAULT 0,
  created_at TEXT NOT NULL);
CREATE TABLE tokens(
  id INTEGER PRIMARY KEY,
  user_id INTEGER NOT NULL REFERENCES users(id) ON DELETE CASCADE,
  sha256 TEXT NOT NULL UNIQUE,
  created_at TEXT NOT NULL,
  revoked_at TEXT);
)sql"},
    Migration{2, "cases, jobs and their event log", R"sql(
CREATE TABLE cases(
  id INTEGER PRIMARY KEY,
  owner_id INTEGER NOT NULL REFERENCES users(id),
  name TEXT NOT NULL,
  document TEXT NOT NULL,
  particles INTEGER NOT NULL,
  bonds INTEGER NOT NULL,
  created_at TEXT NOT NULL);
CREATE INDEX cases_owner ON cases(owner_id, id);
CREATE TABLE jobs(
  id INTEGER PRIMARY KEY,
  owner_id INTEGER NOT NULL REFERENCES users(id),
  case_id INTEGER REFERENCES cases(id) ON DELETE SET NULL,
  rerun_of INTEGER REFERENCES jobs(id) ON DELETE SET NULL,
  case_name TEXT NOT NULL,
  document TEXT NOT NULL,
  particles INTEGER NOT NULL,
  state TEXT NOT NULL CHECK(state IN ('queued','running','succeeded','failed','cancelled')),
  attempt INTEGER NOT NULL DEFAULT 0,
  cancel_requested INTEGER NOT NULL DEFAULT 0,
  created_at TEXT NOT NULL,
  started_at TEXT,
  finished_at TEXT,
  progress TEXT,
  summary TEXT,
  error TEXT,
  last_seq INTEGER NOT NULL DEFAULT 0);
CREATE INDEX jobs_state ON jobs(state, id);
CREATE INDEX jobs_owner ON jobs(owner_id, id);
CREATE TABLE job_events(
  job_id INTEGER NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,
  seq INTEGER NOT NULL,
  kind TEXT NOT NULL,
  data TEXT NOT NULL,
  created_at TEXT NOT NULL,
  PRIMARY KEY(job_id, seq)) WITHOUT ROWID;
CREATE TABLE list_events(
  seq INTEGER PRIMARY KEY AUTOINCREMENT,
  job_id INTEGER NOT NULL,
  kind TEXT NOT NULL,
  data TEXT NOT NULL,
  created_at TEXT NOT NULL);
CREATE TABLE idempotency_keys(
  user_id INTEGER NOT NULL REFERENCES users(id) ON DELETE CASCADE,
  key TEXT NOT NULL,
  request_sha256 TEXT NOT NULL,
  job_id INTEGER NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,
  created_at TEXT NOT NULL,
  PRIMARY KEY(user_id, key)) WITHOUT ROWID;
)sql"},
    Migration{3, "results: curve points, reference body, damage snapshots", R"sql(
CREATE TABLE curve_points(
  job_id INTEGER NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,
  idx INTEGER NOT NULL,
  step INTEGER NOT NULL,
  time_s REAL NOT NULL,
  stage_index INTEGER NOT NULL,
  broken_bonds INTEGER NOT NULL,
  displacement_m TEXT NOT NULL,
  force_N TEXT NOT NULL,
  PRIMARY KEY(job_id, idx)) WITHOUT ROWID;
CREATE TABLE job_bodies(
  job_id INTEGER PRIMARY KEY REFERENCES jobs(id) ON DELETE CASCADE,
  particles INTEGER NOT NULL,
  positions BLOB NOT NULL);
CREATE TABLE snapshots(
  job_id INTEGER NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,
  idx INTEGER NOT NULL,
  step INTEGER NOT NULL,
  time_s REAL NOT NULL,
  stage_index INTEGER NOT NULL,
  particles INTEGER NOT NULL,
  data BLOB NOT NULL,
  PRIMARY KEY(job_id, idx));
)sql"},
    Migration{4, "checkpoints: one solver state per job, the job's thread count, where it resumed",
              R"sql(
ALTER TABLE jobs ADD COLUMN threads INTEGER;
ALTER TABLE jobs ADD COLUMN resumed_from_step INTEGER;
CREATE TABLE job_checkpoints(
  job_id INTEGER PRIMARY KEY REFERENCES jobs(id) ON DELETE CASCADE,
  step INTEGER NOT NULL,
  created_at TEXT NOT NULL,
  blob BLOB NOT NULL);
)sql"},
    Migration{5, "studies: a plan of runs, each member an ordinary job", R"sql(
CREATE TABLE studies(
  id INTEGER PRIMARY KEY,
  owner_id INTEGER NOT NULL REFERENCES users(id),
  kind TEXT NOT NULL CHECK(kind IN ('reproduce','sweep')),
  request TEXT NOT NULL,
  members INTEGER NOT NULL CHECK(members > 0),
  cancel_requested INTEGER NOT NULL DEFAULT 0,
  created_at TEXT NOT NULL);
CREATE INDEX studies_owner ON studies(owner_id, id);
CREATE TABLE study_members(
  study_id INTEGER NOT NULL REFERENCES studies(id) ON DELETE CASCADE,
  idx INTEGER NOT NULL,
  key TEXT NOT NULL,
  job_id INTEGER REFERENCES jobs(id) ON DELETE SET NULL,
  observables TEXT,
  PRIMARY KEY(study_id, idx)) WITHOUT ROWID;
CREATE UNIQUE INDEX study_members_job ON study_members(job_id);
)sql"},
    Migration{6, "where a job runs: its executor, MPI ranks, the scheduler's id, state and node",
              R"sql(
ALTER TABLE jobs ADD COLUMN ranks INTEGER NOT NULL DEFAULT 1 CHECK(ranks >= 1);
ALTER TABLE jobs ADD COLUMN executor TEXT;
ALTER TABLE jobs ADD COLUMN external_id TEXT;
ALTER TABLE jobs ADD COLUMN external_state TEXT;
ALTER TABLE jobs ADD COLUMN node TEXT;
)sql"},
    Migration{7,
              "storage accounting (bytes per job by kind, kept by triggers), quotas, pinned and "
              "pruned jobs",
              R"sql(
ALTER TABLE users ADD COLUMN quota_bytes INTEGER CHECK(quota_bytes IS NULL OR quota_bytes >= 0);
ALTER TABLE jobs ADD COLUMN pinned INTEGER NOT NULL DEFAULT 0;
ALTER TABLE jobs ADD COLUMN pruned_at TEXT;
ALTER TABLE jobs ADD COLUMN not_kept TEXT;
CREATE INDEX jobs_finished ON jobs(finished_at) WHERE finished_at IS NOT NULL;
CREATE TABLE job_usage(
  job_id INTEGER PRIMARY KEY REFERENCES jobs(id) ON DELETE CASCADE,
  snapshots INTEGER NOT NULL DEFAULT 0,
  events INTEGER NOT NULL DEFAULT 0,
  curve INTEGER NOT NULL DEFAULT 0,
  checkpoints INTEGER NOT NULL DEFAULT 0,
  body INTEGER NOT NULL DEFAULT 0,
  folder INTEGER NOT NULL DEFAULT 0);
INSERT INTO job_usage(job_id, snapshots, events, curve, checkpoints, body)
  SELECT j.id,
    (SELECT coalesce(sum(length(data)), 0) FROM snapshots WHERE job_id = j.id),
    (SELECT coalesce(sum(length(kind) + length(data)), 0) FROM job_events WHERE job_id = j.id),
    (SELECT coalesce(sum(length(displacement_m) + length(force_N)), 0) FROM curve_points
      WHERE job_id = j.id),
    (SELECT coalesce(sum(length(blob)), 0) FROM job_checkpoints WHERE job_id = j.id),
    (SELECT coalesce(sum(length(positions)), 0) FROM job_bodies WHERE job_id = j.id)
  FROM jobs j;
CREATE TRIGGER job_usage_row AFTER INSERT ON jobs BEGIN
  INSERT INTO job_usage(job_id) VALUES(NEW.id); END;
CREATE TRIGGER snapshots_usage_in AFTER INSERT ON snapshots BEGIN
  UPDATE job_usage SET snapshots = snapshots + length(NEW.data) WHERE job_id = NEW.job_id; END;
CREATE TRIGGER snapshots_usage_out AFTER DELETE ON snapshots BEGIN
  UPDATE job_usage SET snapshots = snapshots - length(OLD.data) WHERE job_id = OLD.job_id; END;
CREATE TRIGGER events_usage_in AFTER INSERT ON job_events BEGIN
  UPDATE job_usage SET events = events + length(NEW.kind) + length(NEW.data)
  WHERE job_id = NEW.job_id; END;
CREATE TRIGGER events_usage_out AFTER DELETE ON job_events BEGIN
  UPDATE job_usage SET events = events - length(OLD.kind) - length(OLD.data)
  WHERE job_id = OLD.job_id; END;
CREATE TRIGGER curve_usage_in AFTER INSERT ON curve_points BEGIN
  UPDATE job_usage SET curve = curve + length(NEW.displacement_m) + length(NEW.force_N)
  WHERE job_id = NEW.job_id; END;
CREATE TRIGGER curve_usage_out AFTER DELETE ON curve_points BEGIN
  UPDATE job_usage SET curve = curve - length(OLD.displacement_m) - length(OLD.force_N)
  WHERE job_id = OLD.job_id; END;
CREATE TRIGGER checkpoints_usage_in AFTER INSERT ON job_checkpoints BEGIN
  UPDATE job_usage SET checkpoints = checkpoints + length(NEW.blob) WHERE job_id = NEW.job_id; END;
CREATE TRIGGER checkpoints_usage_out AFTER DELETE ON job_checkpoints BEGIN
  UPDATE job_usage SET checkpoints = checkpoints - length(OLD.blob) WHERE job_id = OLD.job_id; END;
CREATE TRIGGER bodies_usage_in AFTER INSERT ON job_bodies BEGIN
  UPDATE job_usage SET body = body + length(NEW.positions) WHERE job_id = NEW.job_id; END;
CREATE TRIGGER bodies_usage_out AFTER DELETE ON job_bodies BEGIN
  UPDATE job_usage SET body = body - length(OLD.positions) WHERE job_id = OLD.job_id; END;
)sql"},
};

// The columns the store reads from each table of the studies (migration 5): a
// store whose tables lack one was not written by this schema and is refused
// rather than failing later, request by request.
struct ExpectedTable {
    std::string_view name;
    std::array<std::string_view, 7> columns;  // empty entries unused
};
constexpr std::array kCheckedTables{
    ExpectedTable{
        "studies",
        {"id", "owner_id", "kind", "request", "members", "cancel_requested", "created_at"}},
    ExpectedTable{"study_members", {"study_id", "idx", "key", "job_id", "observables", "", ""}},
};
// Migration 6's columns of jobs.
constexpr ExpectedTable kPlacementColumns{
    "jobs", {"ranks", "executor", "external_id", "external_state", "node", "", ""}};

void check_tables(Database& db, const std::string& path, std::span<const ExpectedTable> tables) {
    for (const auto& t : tables) {
        auto st = db.prepare("SELECT name FROM pragma_table_info(?)");
        st.bind(1, t.name);
        std::vector<std::string> have;
        while (st.step()) have.push_back(st.text(0));
        for (const auto column : t.columns) {
            if (column.empty()) continue;
            if (std::find(have.begin(), have.end(), column) == have.end())
                throw ForeignDatabase(path + ": table " + std::string(t.name) +
                                      (have.empty() ? " is missing" : " has no column " + std::string(column)) +
                                      "; the store is damaged or not written by this schema, and is left as it is");
        }
    }
}

int scalar_int(Database& db, std::string_view sql) {
    auto st = db.prepare(sql);
    return st.step() ? static_cast<int>(st.int64(0)) : 0;
}

}  // namespace

bool enable_incremental_vacuum(Database& db, const std::string& path) {
    if (scalar_int(db, "PRAGMA auto_vacuum") == 2) return true;
    // Switching an existing file to incremental auto-vacuum takes one VACUUM:
    // it rewrites the whole file and needs as much free space again. When that
    // fails (a full disk), the store works on and the next start or prune tries again.
    try {
        db.exec("PRAGMA auto_vacuum=INCREMENTAL");
        db.exec("VACUUM");
    } catch (const SqliteError& e) {
        std::cerr << "peridynd: " << path
                  << ": could not switch to incremental auto-vacuum, so pruned space stays in the "
                     "file for now: "
                  << e.what() << std::endl;
        return false;
    }
    std::cerr << "peridynd: " << path
              << ": switched to incremental auto-vacuum (one VACUUM, done once)" << std::endl;
    return true;
}

int latest_schema_version() { return kMigrations.back().version; }

int migrate(Database& db, const std::string& path) {
    int application_id = 0;
    int table_count = 0;
    try {
        application_id = scalar_int(db, "PRAGMA application_id");
        table_count = scalar_int(db, "SELECT count(*) FROM sqlite_schema");
    } catch (const SqliteError& e) {
        throw ForeignDatabase(path + " is not a SQLite database (" + e.what() + ")");
    }
    const bool fresh = table_count == 0 && application_id == 0;
    if (!fresh && application_id != kApplicationId) {
        throw ForeignDatabase(path + " is a SQLite database but not a peridyn store (application_id " +
                              std::to_string(application_id) + "); refusing to touch it");
    }
    int current = 0;
    if (!fresh) {
        current = scalar_int(db, "SELECT coalesce(max(version), 0) FROM schema_version");
        if (current > latest_schema_version()) {
            throw ForeignDatabase(path + " has schema version " + std::to_string(current) +
                                  ", newer than this peridynd knows (" +
                                  std::to_string(latest_schema_version()) +
                                  "); upgrade peridynd, the store is left as it is");
        }
    }

    // Checked before anything is written, so a refused store is left as it was.
    if (current >= 5) check_tables(db, path, kCheckedTables);
    if (current >= 6) check_tables(db, path, std::span(&kPlacementColumns, 1));

    // A fresh file gets incremental auto-vacuum before its first table (the
    // setting needs no VACUUM then); an older one gets it with migration 7.
    if (fresh) db.exec("PRAGMA auto_vacuum=INCREMENTAL");
    db.exec("PRAGMA journal_mode=WAL");
    db.exec("PRAGMA synchronous=NORMAL");
    db.exec("PRAGMA foreign_keys=ON");
    // REPLACE fires the delete triggers that keep job_usage right (migration 7).
    db.exec("PRAGMA recursive_triggers=ON");
    if (fresh) {
        Transaction tx(db);
        db.exec("PRAGMA application_id=" + std::to_string(kApplicationId));
        db.exec(
            "CREATE TABLE schema_version(version INTEGER PRIMARY KEY, description TEXT NOT NULL, "
            "applied_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ','now')))");
        tx.commit();
    }
    for (const auto& m : kMigrations) {
        if (m.version <= current) continue;
        Transaction tx(db);
        db.exec(m.sql);
        db.prepare("INSERT INTO schema_version(version, description) VALUES(?, ?)")
            .bind(1, m.version)
            .bind(2, m.description)
            .run();
        tx.commit();
        current = m.version;
    }
    enable_incremental_vacuum(db, path);
    return current;
}

}  // namespace peridyn::server
