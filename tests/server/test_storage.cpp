// Storage on a shared box, against a real peridynd: bytes accounted per job,
// user and study (checked against the rows themselves); quotas refusing
// submissions and thinning a running job; retention pruning old finished jobs
// (not pinned ones) with the file shrinking; an online backup taken while a
// job runs, served by a second server; and a full disk on a small tmpfs.
#include <sqlite3.h>
#include <sys/mount.h>
#include <unistd.h>

#include <fstream>

#include "http/auth.hpp"
#include "live_server.hpp"
#include "store/store.hpp"

using namespace peridyn::test;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

std::int64_t submit(const Client& client, const json& document, int expect = 202) {
    auto r = client.post("/api/v1/jobs", {{"case", document}});
    EXPECT_EQ(r.status, expect) << r.body;
    return r.status == 202 ? r.json().value("id", std::int64_t{0}) : 0;
}

std::string job_path(std::int64_t id) { return "/api/v1/jobs/" + std::to_string(id); }

// The quick case with a snapshot every `every` steps: many snapshots, small body.
json snapshot_heavy_case(int every) {
    json c = test_case("quick");
    c["outputs"]["snapshot_every"] = every;
    return c;
}

// One integer a query gives, from a store file opened read-only.
std::int64_t scalar(const fs::path& db, const std::string& sql) {
    sqlite3* h = nullptr;
    EXPECT_EQ(sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
    sqlite3_stmt* st = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(h, sql.c_str(), -1, &st, nullptr), SQLITE_OK) << sql;
    std::int64_t value = -1;
    if (st && sqlite3_step(st) == SQLITE_ROW) value = sqlite3_column_int64(st, 0);
    sqlite3_finalize(st);
    sqlite3_close(h);
    return value;
}

std::string integrity(const fs::path& db) {
    sqlite3* h = nullptr;
    sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr);
    sqlite3_stmt* st = nullptr;
    sqlite3_prepare_v2(h, "PRAGMA integrity_check", -1, &st, nullptr);
    std::string out = st && sqlite3_step(st) == SQLITE_ROW
                          ? reinterpret_cast<const char*>(sqlite3_column_text(st, 0))
                          : "no answer";
    sqlite3_finalize(st);
    sqlite3_close(h);
    return out;
}

// Polls the job until pred holds (an event the test needs: a field set).
json wait_for_job(const Client& client, std::int64_t id,
                  const std::function<bool(const json&)>& pred, double timeout_s = 60) {
    auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    json job;
    while (std::chrono::steady_clock::now() < deadline) {
        auto r = client.get(job_path(id));
        if (r.status == 200 && pred(job = r.json())) return job;
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    ADD_FAILURE() << "job " << id << " never reached the awaited condition; last: " << job.dump();
    return job;
}

const std::vector<std::string> kArgs = {"--workers",           "1",  "--threads", "1",
                                        "--progress-interval", "0.1"};

}  // namespace

// ---- accounting and quotas ----

// The counters the triggers keep follow replacements and deletions, with
// several connections writing (each must set recursive_triggers).
TEST(StorageCounters, AReplacedRowCountsOnceAFinishedJobsCheckpointGoesAndAQuotaRefuses) {
    const fs::path dir = make_temp_dir("peridyn-counters");
    {
        peridyn::server::Store store((dir / "s.db").string(), 3);
        store.add_token("carol", false, peridyn::server::sha256_hex("c"));
        const auto owner = store.user_by_name("carol")->id;
        peridyn::server::NewJob job;
        job.owner_id = owner;
        job.case_name = "c";
        job.document = std::string(500, 'x');
        ASSERT_EQ(store.submit_job(job, 0).outcome,
                  peridyn::server::SubmitResult::Outcome::created);
        std::vector<peridyn::server::StoredEvent> events;
        const auto claimed = store.claim_next_job(events);
        ASSERT_TRUE(claimed);
        peridyn::DamageSnapshot meta;
        const std::vector<std::byte> small(100), large(300), checkpoint(1000);
        store.store_snapshot(claimed->id, 0, meta, small);
        store.store_snapshot(claimed->id, 0, meta, large);  // the same index, replaced
        store.store_snapshot(claimed->id, 1, meta, small);
        store.save_checkpoint(claimed->id, 10, checkpoint);
        store.save_checkpoint(claimed->id, 20, checkpoint);
        auto usage = store.get_job(claimed->id)->usage;
        EXPECT_EQ(usage.snapshots, 400);
        EXPECT_EQ(usage.checkpoints, 1000);
        EXPECT_EQ(usage.case_document, 500);
        store.finish_job(claimed->id, "succeeded", std::nullopt, std::nullopt);
        usage = store.get_job(claimed->id)->usage;
        EXPECT_EQ(usage.checkpoints, 0);
        EXPECT_GT(usage.events, 0);
        const auto total = store.user_usage(owner).at(0).total();
        EXPECT_EQ(total, usage.total());

        ASSERT_TRUE(store.set_quota("carol", total));
        const auto refused = store.submit_job(job, 0);
        EXPECT_EQ(refused.outcome, peridyn::server::SubmitResult::Outcome::over_quota);
        EXPECT_EQ(refused.usage_bytes, total);
        EXPECT_EQ(refused.quota_bytes, total);
        EXPECT_EQ(store.job_counts().queued, 0);
        ASSERT_TRUE(store.set_quota("carol", total + 1));
        EXPECT_EQ(store.submit_job(job, 0).outcome,
                  peridyn::server::SubmitResult::Outcome::created);
        EXPECT_FALSE(store.set_quota("nobody", 1));
    }
    fs::remove_all(dir);
}

class StorageAccounting : public LiveServer {
protected:
    static void SetUpTestSuite() { start_server(kArgs); }
};

TEST_F(StorageAccounting, AJobsBytesByKindAreThoseOfItsRowsAndSumPerUserInMeAdminAndMetrics) {
    const auto id = submit(bob(), snapshot_heavy_case(50));
    auto job = wait_for_state(bob(), id, {"succeeded"});
    const auto& bytes = job["storage"]["bytes"];
    const std::string where = " WHERE job_id = " + std::to_string(id);
    // Computed independently from the rows themselves.
    EXPECT_EQ(bytes["snapshots"], scalar(db, "SELECT sum(length(data)) FROM snapshots" + where));
    EXPECT_EQ(bytes["curve"], scalar(db,
                                     "SELECT sum(length(displacement_m) + length(force_N)) "
                                     "FROM curve_points" +
                                         where));
    EXPECT_EQ(bytes["events"],
              scalar(db, "SELECT sum(length(kind) + length(data)) FROM job_events" + where));
    EXPECT_EQ(bytes["body"], scalar(db, "SELECT sum(length(positions)) FROM job_bodies" + where));
    EXPECT_EQ(bytes["checkpoints"], 0) << "a finished job's checkpoint is dropped";
    EXPECT_EQ(bytes["case"],
              scalar(db, "SELECT length(document) FROM jobs WHERE id = " + std::to_string(id)));
    EXPECT_GT(bytes["snapshots"].get<std::int64_t>(), 8 * 1000) << "9 snapshots of the quick case";
    const std::int64_t total = job["storage"]["total_bytes"];
    EXPECT_EQ(total, bytes["database"].get<std::int64_t>() + bytes["folder"].get<std::int64_t>());

    // Bob owns this one job and no case: his usage is its bytes.
    auto me = bob().get("/api/v1/me").json();
    EXPECT_EQ(me["storage"]["total_bytes"], total) << me.dump();
    EXPECT_EQ(me["storage"]["jobs"], 1);
    EXPECT_TRUE(me["storage"]["quota_bytes"].is_null());

    EXPECT_EQ(bob().get("/api/v1/admin/usage").status, 403);
    auto usage = root().get("/api/v1/admin/usage");
    ASSERT_EQ(usage.status, 200) << usage.body;
    bool listed = false;
    const json users = usage.json()["users"];
    for (const auto& u : users)
        if (u["name"] == "bob") listed = (u["total_bytes"] == total);
    EXPECT_TRUE(listed) << usage.body;
    EXPECT_GT(usage.json()["database_file_bytes"].get<std::int64_t>(), total);

    auto metrics = anonymous().get("/metrics");
    ASSERT_EQ(metrics.status, 200);
    EXPECT_NE(metrics.body.find("peridyn_user_stored_bytes{user=\"bob\"} " + std::to_string(total)),
              std::string::npos)
        << metrics.body.substr(0, 4000);
}

TEST_F(StorageAccounting, OverQuotaASubmissionIsRefusedAndARunningJobKeepsItsCurveAndFinalState) {
    // A quota the first job crosses part-way: its body and first snapshots fit, the rest do not.
    const std::int64_t quota = 12'000;
    auto set =
        root().request("PUT", "/api/v1/admin/users/alice/quota",
                       json{{"quota_bytes", quota}}.dump(), {{"Content-Type", "application/json"}});
    ASSERT_EQ(set.status, 200) << set.body;
    EXPECT_EQ(alice()
                  .request("PUT", "/api/v1/admin/users/alice/quota",
                           json{{"quota_bytes", -1}}.dump(), {{"Content-Type", "application/json"}})
                  .status,
              403);
    EXPECT_EQ(root()
                  .request("PUT", "/api/v1/admin/users/alice/quota",
                           json{{"quota_bytes", -1}}.dump(), {{"Content-Type", "application/json"}})
                  .status,
              422);

    const auto id = submit(alice(), snapshot_heavy_case(25));
    auto job = wait_for_state(alice(), id, {"succeeded", "failed"});
    ASSERT_EQ(job["state"], "succeeded") << job.dump();
    const auto& note = job["storage"]["not_kept"];
    ASSERT_TRUE(note.is_object()) << job.dump();
    EXPECT_GT(note["snapshots"].get<int>(), 0);
    EXPECT_NE(note["reason"].get<std::string>().find("quota"), std::string::npos);
    // The curve is whole (400 steps, a point every 8: 51 with step 0), and the last
    // snapshot is the final state.
    const auto curve_points = alice().get(job_path(id) + "/curve").json()["points"].size();
    EXPECT_GT(curve_points, 40u) << "a point every 8 of 400 steps";
    auto snapshots = alice().get(job_path(id) + "/snapshots").json()["items"];
    ASSERT_FALSE(snapshots.empty());
    EXPECT_EQ(snapshots.back()["step"], job["summary"]["steps"]);
    EXPECT_LT(snapshots.size(), 17u) << "400 / 25 + 1 snapshots would all be kept without a quota";

    // Over quota now: refused, naming usage and quota, and nothing queued.
    const auto jobs_before = alice().get("/api/v1/jobs?owner=me&limit=200").items().size();
    auto refused = alice().post("/api/v1/jobs", {{"case", test_case("quick")}});
    EXPECT_EQ(refused.status, 409) << refused.body;
    const std::string detail = refused.json()["detail"];
    EXPECT_NE(detail.find(std::to_string(quota)), std::string::npos) << detail;
    EXPECT_NE(detail.find(std::to_string(
                  alice().get("/api/v1/me").json()["storage"]["total_bytes"].get<std::int64_t>())),
              std::string::npos)
        << detail;
    EXPECT_EQ(alice().get("/api/v1/jobs?owner=me&limit=200").items().size(), jobs_before);
    EXPECT_EQ(alice().post("/api/v1/jobs/" + std::to_string(id) + "/rerun", json::object()).status,
              409);

    // The command line lifts it while the server runs.
    std::string output;
    ASSERT_EQ(run_peridynd({"quota", "set", "alice", "none", "--db", db.string()}, &output), 0)
        << output;
    EXPECT_EQ(run_peridynd({"quota", "set", "alice", "12kB", "--db", db.string()}, &output), 1);
    EXPECT_NE(output.find("BYTES"), std::string::npos) << output;
    const auto again = submit(alice(), snapshot_heavy_case(25));
    EXPECT_EQ(wait_for_state(alice(), again, {"succeeded", "failed"})["state"], "succeeded");
    EXPECT_EQ(alice().get(job_path(again) + "/curve").json()["points"].size(), curve_points)
        << "the job over quota kept its whole curve";
    EXPECT_GT(alice().get(job_path(again) + "/snapshots").json()["items"].size(), snapshots.size());
}

// ---- retention ----

class StorageRetention : public ::testing::Test {};

TEST_F(StorageRetention, PruningDropsTheBulkOfOldUnpinnedJobsKeepsTheirResultsAndShrinksTheFile) {
    ScratchStore scratch("peridynd-retention");
    std::int64_t kept = 0, pruned = 0;
    json curve_before, summary_before, kept_snapshots_before;
    {
        ServerProcess server(scratch.db, kArgs);
        server.start();
        Client alice(server.port(), scratch.alice_token);
        pruned = submit(alice, snapshot_heavy_case(10));
        kept = submit(alice, snapshot_heavy_case(10));
        wait_for_state(alice, pruned, {"succeeded"});
        wait_for_state(alice, kept, {"succeeded"});
        EXPECT_EQ(alice.post(job_path(kept) + "/pin", json::object()).status, 200);
        EXPECT_EQ(Client(server.port()).post(job_path(kept) + "/pin", json::object()).status, 401);
        curve_before = alice.get(job_path(pruned) + "/curve").json();
        summary_before = alice.get(job_path(pruned) + "/summary").json();
        kept_snapshots_before = alice.get(job_path(kept) + "/snapshots").json();
        EXPECT_GE(kept_snapshots_before["items"].size(), 40u) << "a snapshot every 10 of 400 steps";
        EXPECT_EQ(server.terminate(), 0) << server.log();
    }
    const auto size_before = fs::file_size(scratch.db);
    // A clock two days on: both jobs are a day older than the policy allows.
    const auto later = std::chrono::system_clock::now() + std::chrono::hours(48);
    const std::time_t t = std::chrono::system_clock::to_time_t(later);
    char now[40];
    std::strftime(now, sizeof now, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
    std::string output;
    ASSERT_EQ(
        run_peridynd({"prune", "--older-than-days", "1", "--now", now, "--db", scratch.db.string()},
                     &output),
        0)
        << output;
    EXPECT_NE(output.find("pruned 1 job(s)"), std::string::npos) << output;
    const auto size_after = fs::file_size(scratch.db);
    EXPECT_LT(size_after + 40 * 1000, size_before)
        << "the file gives back the 40 dropped snapshots' pages: " << size_before << " -> "
        << size_after;
    EXPECT_EQ(integrity(scratch.db), "ok");

    ServerProcess server(scratch.db, kArgs);
    server.start();
    Client alice(server.port(), scratch.alice_token);
    auto job = alice.get(job_path(pruned)).json();
    EXPECT_TRUE(job["storage"]["pruned_at"].is_string()) << job.dump();
    EXPECT_EQ(job["storage"]["bytes"]["checkpoints"], 0);
    auto snapshots = alice.get(job_path(pruned) + "/snapshots").json()["items"];
    ASSERT_EQ(snapshots.size(), 1u) << "only the final state";
    EXPECT_EQ(snapshots[0]["step"], job["summary"]["steps"]);
    EXPECT_EQ(alice.get(job_path(pruned) + "/curve").json(), curve_before);
    EXPECT_EQ(alice.get(job_path(pruned) + "/summary").json(), summary_before);
    EXPECT_EQ(alice.get(job_path(pruned) + "/case").status, 200);
    auto pinned = alice.get(job_path(kept)).json();
    EXPECT_TRUE(pinned["storage"]["pruned_at"].is_null());
    EXPECT_TRUE(pinned["storage"]["pinned"].get<bool>());
    EXPECT_EQ(alice.get(job_path(kept) + "/snapshots").json(), kept_snapshots_before);
    EXPECT_EQ(server.terminate(), 0) << server.log();
}

TEST_F(StorageRetention, TheServersPassPrunesAJobOnceItIsOlderThanTheDaysGiven) {
    ScratchStore scratch("peridynd-retention-pass");
    auto args = kArgs;
    for (std::string a : {"--retain-snapshots-days", "0", "--retention-interval", "0.2"})
        args.push_back(a);
    ServerProcess server(scratch.db, args);
    server.start();
    Client alice(server.port(), scratch.alice_token);
    const auto id = submit(alice, snapshot_heavy_case(50));
    auto job = wait_for_job(alice, id,
                            [](const json& j) { return j["storage"]["pruned_at"].is_string(); });
    EXPECT_EQ(job["state"], "succeeded");
    EXPECT_EQ(alice.get(job_path(id) + "/snapshots").json()["items"].size(), 1u);
    EXPECT_FALSE(alice.get(job_path(id) + "/curve").json()["points"].empty());
    EXPECT_EQ(server.terminate(), 0) << server.log();
}

// ---- online backup ----

TEST(StorageBackup, ABackupTakenWhileAJobRunsServesEveryFinishedJobCurveAndStudyAsTheOriginal) {
    ScratchStore scratch("peridynd-backup");
    const fs::path to = scratch.dir / "backup";
    auto args = kArgs;
    args[1] = "2";  // two workers: the long job runs beside the study's members
    ServerProcess server(scratch.db, args);
    server.start();
    Client alice(server.port(), scratch.alice_token);
    std::vector<std::int64_t> finished{submit(alice, test_case("quick")),
                                       submit(alice, snapshot_heavy_case(50))};
    auto study = alice.post(
        "/api/v1/studies",
        {{"base_case", test_case("quick")},
         {"sweep", json::array({{{"path", "/material/E"}, {"values", {2.27e8, 3.0e8}}}})}});
    ASSERT_EQ(study.status, 202) << study.body;
    const std::int64_t study_id = study.json()["id"];
    for (auto id : finished) wait_for_state(alice, id, {"succeeded"});
    const std::string study_path = "/api/v1/studies/" + std::to_string(study_id);
    auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    while (alice.get(study_path).json()["state"] != "succeeded" &&
           std::chrono::steady_clock::now() < deadline)
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
    ASSERT_EQ(alice.get(study_path).json()["state"], "succeeded");
    // A job writing while the backup is taken.
    const auto running = submit(alice, test_case("long"));
    wait_for_job(alice, running, [](const json& j) {
        return j["state"] == "running" && j["progress"].is_object();
    });

    std::string output;
    ASSERT_EQ(run_peridynd({"backup", "--db", scratch.db.string(), "--to", to.string()}, &output),
              0)
        << output;
    EXPECT_NE(output.find("1 of them running"), std::string::npos) << output;
    EXPECT_EQ(run_peridynd({"backup", "--db", scratch.db.string(), "--to", to.string()}, &output),
              1)
        << "a backup never overwrites one";
    EXPECT_NE(output.find("not empty"), std::string::npos) << output;

    const fs::path copy = to / scratch.db.filename();
    EXPECT_EQ(integrity(copy), "ok");
    ServerProcess restored(copy, kArgs);
    restored.start();
    Client original_client(server.port(), scratch.alice_token);
    Client restored_client(restored.port(), scratch.alice_token);
    auto original_jobs = original_client.get("/api/v1/jobs?limit=200").items();
    std::size_t compared = 0;
    for (const auto& j : original_jobs) {
        if (j["state"] != "succeeded") continue;
        const std::int64_t id = j["id"];
        auto restored_job = restored_client.get(job_path(id));
        ASSERT_EQ(restored_job.status, 200) << "job " << id << " is missing from the backup";
        for (auto key : {"state", "case_name", "summary", "owner", "finished_at", "particles"})
            EXPECT_EQ(restored_job.json()[key], j[key]) << "job " << id << " " << key;
        for (auto part : {"/curve", "/summary", "/snapshots", "/case"})
            EXPECT_EQ(restored_client.get(job_path(id) + part).body,
                      original_client.get(job_path(id) + part).body)
                << "job " << id << part;
        ++compared;
    }
    EXPECT_EQ(compared, 4u) << "two jobs and the study's two members";
    auto original_study = original_client.get(study_path).json();
    auto restored_study = restored_client.get(study_path).json();
    EXPECT_EQ(restored_study["state"], original_study["state"]);
    EXPECT_EQ(restored_study["members"], original_study["members"]);
    EXPECT_EQ(restored_client.get(study_path + "/tables").body,
              original_client.get(study_path + "/tables").body);
    // The job running at the snapshot is in the copy, queued again to run.
    auto requeued = restored_client.get(job_path(running));
    ASSERT_EQ(requeued.status, 200);
    EXPECT_NE(requeued.json()["state"], "succeeded");
    EXPECT_EQ(restored.terminate(), 0) << restored.log();
    EXPECT_EQ(server.terminate(), 0) << server.log();
}

// ---- a full disk ----

// A size-limited tmpfs mounted for the test (root only), unmounted at its end.
struct SmallFileSystem {
    explicit SmallFileSystem(const std::string& size) {
        dir = make_temp_dir("peridynd-fulldisk");
        if (geteuid() != 0) {
            why_not = "mounting a size-limited tmpfs needs root";
            return;
        }
        const std::string options = "size=" + size;
        if (mount("tmpfs", dir.c_str(), "tmpfs", 0, options.c_str()) != 0) {
            why_not =
                std::string("mount -t tmpfs -o ") + options + " failed: " + std::strerror(errno);
            return;
        }
        mounted = true;
    }
    ~SmallFileSystem() {
        if (mounted) umount2(dir.c_str(), MNT_DETACH);
        std::error_code ec;
        fs::remove_all(dir, ec);
    }
    fs::path dir;
    bool mounted = false;
    std::string why_not;
};

// Writes zeros until the file system refuses; returns the bytes written.
std::int64_t fill(const fs::path& file) {
    std::ofstream out(file, std::ios::binary);
    const std::vector<char> block(64 * 1024, 0);
    std::int64_t written = 0;
    while (out.write(block.data(), static_cast<std::streamsize>(block.size())) && out.flush())
        written += static_cast<std::int64_t>(block.size());
    out.clear();
    const std::vector<char> byte(1, 0);
    while (out.write(byte.data(), 1) && out.flush()) ++written;  // the last partial block
    return written;
}

TEST(StorageFullDisk, TheRunningJobFailsSayingSoReadsGoOnSubmissionsWaitAndSpaceBackResumesThem) {
    SmallFileSystem small("16m");
    if (!small.mounted) GTEST_SKIP() << small.why_not;
    const fs::path db = small.dir / "store.db";
    const std::string token = add_token(db, "alice");
    ServerProcess server(
        db, {"--workers", "1", "--threads", "1", "--progress-interval", "0.05",
             "--checkpoint-interval", "0", "--min-free-mb", "1", "--disk-reserve-mb", "1"});
    server.start();
    Client alice(server.port(), token);

    const auto done = submit(alice, test_case("quick"));
    wait_for_state(alice, done, {"succeeded"});
    const auto curve_before = alice.get(job_path(done) + "/curve").body;
    const auto job_before = alice.get(job_path(done)).json();
    EXPECT_TRUE(fs::exists(small.dir / "peridyn.reserve"));

    // A job that keeps writing snapshots, running when the disk fills.
    json writer = test_case("long");
    writer["outputs"]["snapshot_every"] = 50;
    writer["outputs"]["curve_every"] = 20;
    const auto running = submit(alice, writer);
    wait_for_job(alice, running, [](const json& j) {
        return j["state"] == "running" && j["progress"].is_object();
    });
    const fs::path filler = small.dir / "filler";
    fill(filler);
    auto failed = wait_for_state(alice, running, {"failed", "succeeded"}, 120);
    ASSERT_EQ(failed["state"], "failed") << failed.dump();
    const std::string error = failed["error"];
    EXPECT_NE(error.find("disk"), std::string::npos) << error;
    EXPECT_NE(error.find("full"), std::string::npos) << error;

    // Reads go on; new work is refused with 507 and queues nothing.
    EXPECT_EQ(alice.get(job_path(done) + "/curve").body, curve_before);
    EXPECT_EQ(alice.get("/api/v1/jobs").status, 200);
    EXPECT_EQ(alice.get("/api/v1/health").status, 200);
    const auto count = alice.get("/api/v1/jobs?limit=200").items().size();
    auto refused = alice.post("/api/v1/jobs", {{"case", test_case("quick")}});
    EXPECT_EQ(refused.status, 507) << refused.body;
    EXPECT_NE(refused.json()["detail"].get<std::string>().find("full"), std::string::npos)
        << refused.body;
    EXPECT_EQ(alice.get("/api/v1/jobs?limit=200").items().size(), count);

    // Space freed: accepted again, without a restart, and the job runs.
    fs::remove(filler);
    const auto after = submit(alice, test_case("quick"));
    ASSERT_NE(after, 0);
    EXPECT_EQ(wait_for_state(alice, after, {"succeeded", "failed"})["state"], "succeeded");
    EXPECT_TRUE(fs::exists(small.dir / "peridyn.reserve")) << "the reserve is set aside again";
    EXPECT_EQ(server.terminate(), 0) << server.log();

    // Nothing stored was lost or corrupted.
    EXPECT_EQ(integrity(db), "ok");
    ServerProcess again(db, {"--min-free-mb", "1", "--disk-reserve-mb", "1"});
    again.start();
    Client reader(again.port(), token);
    EXPECT_EQ(reader.get(job_path(done) + "/curve").body, curve_before);
    EXPECT_EQ(reader.get(job_path(done)).json()["summary"], job_before["summary"]);
    EXPECT_FALSE(reader.get(job_path(running) + "/curve").json()["points"].empty())
        << "the failed job keeps what it stored before the disk filled";
    EXPECT_EQ(again.terminate(), 0) << again.log();
}
