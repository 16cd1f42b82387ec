// Checkpoint and resume against a real peridynd: a job killed with kill -9
// after a checkpoint continues from it on restart and ends with the curve of
// an uninterrupted run of the same case; an unreadable checkpoint is set
// aside and the job runs again from the start.
#include <sqlite3.h>

#include <cmath>

#include "live_server.hpp"

using namespace peridyn::test;
using nlohmann::json;

namespace {

const std::vector<std::string> kArgs = {
    "--workers", "1", "--threads", "1", "--progress-interval", "0.1", "--checkpoint-interval",
    "0.3"};

// The long block pull, cut to a length that runs in seconds on one thread,
// with a denser curve so the comparison covers many points.
json resumable_case(int steps) {
    auto document = test_case("long");
    document["stages"][0]["end"]["steps"] = steps;
    document["outputs"]["curve_every"] = 1000;
    document["outputs"]["snapshot_every"] = 20000;
    return document;
}

std::string job_path(std::int64_t id) { return "/api/v1/jobs/" + std::to_string(id); }

// Polls the job until it is running with a stored checkpoint at or after min_step.
json wait_for_checkpoint(const Client& client, std::int64_t id, std::int64_t min_step,
                         double timeout_s = 60) {
    auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    json job;
    while (std::chrono::steady_clock::now() < deadline) {
        job = client.get(job_path(id)).json();
        if (job["state"] != "running" && job["state"] != "queued") break;
        if (job["checkpoint_step"].is_number_integer() &&
            job["checkpoint_step"].get<std::int64_t>() >= min_step) {
            return job;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ADD_FAILURE() << "job " << id << " stored no checkpoint at step >= " << min_step
                  << "; last: " << job.dump();
    return job;
}

void corrupt_checkpoint(const std::filesystem::path& db, std::int64_t id) {
    sqlite3* h = nullptr;
    ASSERT_EQ(sqlite3_open(db.c_str(), &h), SQLITE_OK);
    sqlite3_stmt* st = nullptr;
    sqlite3_prepare_v2(h, "UPDATE job_checkpoints SET blob = x'0011223344556677' WHERE job_id = ?",
                       -1, &st, nullptr);
    sqlite3_bind_int64(st, 1, id);
    EXPECT_EQ(sqlite3_step(st), SQLITE_DONE);
    EXPECT_EQ(sqlite3_changes(h), 1);
    sqlite3_finalize(st);
    sqlite3_close(h);
}

// Every event of the job's log from the start, up to its end.
std::vector<SseEvent> all_events(unsigned short port, const std::string& token, std::int64_t id) {
    SseClient stream(port, job_path(id) + "/events",
                     {{"Authorization", "Bearer " + token}, {"Last-Event-ID", "0"}});
    std::vector<SseEvent> events;
    while (auto e = stream.next(10)) {
        if (e->comment) continue;
        events.push_back(*e);
        if (e->event == "end") break;
    }
    return events;
}

}  // namespace

TEST(CheckpointResume, AJobKilledAfterACheckpointResumesAndEndsWithTheUninterruptedCurve) {
    constexpr int kSteps = 60000;
    const ScratchStore store("peridynd-resume");
    const auto& db = store.db;
    const auto& token = store.alice_token;
    const auto document = resumable_case(kSteps);
    std::int64_t id = 0, checkpoint_step = 0, last_seq_before_kill = 0;
    {
        ServerProcess first(db, kArgs);
        first.start();
        Client alice(first.port(), token);
        auto r = alice.post("/api/v1/jobs", {{"case", document}});
        ASSERT_EQ(r.status, 202) << r.body;
        id = r.json()["id"];
        // Past the first snapshot (step 20000) and many curve points, so there is something to
        // keep.
        auto job = wait_for_checkpoint(alice, id, 21000);
        ASSERT_EQ(job["state"], "running") << job.dump();
        checkpoint_step = job["checkpoint_step"];
        EXPECT_EQ(job["threads"], 1);
        EXPECT_TRUE(job["resumed_from_step"].is_null());
        last_seq_before_kill = alice.get(job_path(id)).json()["last_event_id"];
        first.kill9();
    }
    ASSERT_GT(checkpoint_step, 0);
    ASSERT_LT(checkpoint_step, kSteps) << "killed too late to show a resume";

    ServerProcess second(db, kArgs);
    second.start();
    Client alice(second.port(), token);
    // The reference: the same case, uninterrupted, queued behind the resumed job.
    auto r = alice.post("/api/v1/jobs", {{"case", document}});
    ASSERT_EQ(r.status, 202) << r.body;
    std::int64_t reference_id = r.json()["id"];

    auto resumed = wait_for_state(alice, id, {"succeeded", "failed", "cancelled"}, 90);
    auto reference = wait_for_state(alice, reference_id, {"succeeded", "failed", "cancelled"}, 90);
    ASSERT_EQ(resumed["state"], "succeeded") << resumed.dump() << second.log();
    ASSERT_EQ(reference["state"], "succeeded") << reference.dump();
    EXPECT_EQ(resumed["attempt"], 2);
    ASSERT_TRUE(resumed["resumed_from_step"].is_number_integer()) << resumed.dump() << second.log();
    EXPECT_GE(resumed["resumed_from_step"].get<std::int64_t>(), checkpoint_step)
        << "it continued the last checkpoint stored before the kill";
    EXPECT_GT(resumed["resumed_from_step"].get<std::int64_t>(), 0) << "not a run from step 0";
    EXPECT_TRUE(reference["resumed_from_step"].is_null());
    EXPECT_TRUE(resumed["checkpoint_step"].is_null()) << "a finished job keeps no checkpoint";
    EXPECT_EQ(resumed["threads"], 1);
    EXPECT_EQ(resumed["summary"]["steps"], kSteps);

    auto curve = alice.get(job_path(id) + "/curve").json()["points"];
    auto expected = alice.get(job_path(reference_id) + "/curve").json()["points"];
    ASSERT_EQ(curve.size(), expected.size());
    ASSERT_GE(expected.size(), static_cast<std::size_t>(kSteps / 1000));
    double worst = 0;
    std::int64_t peak_broken = 0;
    for (std::size_t k = 0; k < curve.size(); ++k) {
        ASSERT_EQ(curve[k]["index"], k);
        ASSERT_EQ(curve[k]["step"], expected[k]["step"]) << "point " << k;
        EXPECT_EQ(curve[k]["broken_bonds"], expected[k]["broken_bonds"]) << "point " << k;
        EXPECT_EQ(curve[k]["time_s"].get<double>(), expected[k]["time_s"].get<double>())
            << "point " << k;
        for (std::size_t o = 0; o < expected[k]["force_N"].size(); ++o) {
            double f0 = expected[k]["force_N"][o], f1 = curve[k]["force_N"][o];
            double u0 = expected[k]["displacement_m"][o], u1 = curve[k]["displacement_m"][o];
            worst = std::max(worst, std::fabs(f1 - f0) / std::max(std::fabs(f0), 1e-30));
            worst = std::max(worst, std::fabs(u1 - u0) / std::max(std::fabs(u0), 1e-30));
        }
        peak_broken = std::max(peak_broken, expected[k]["broken_bonds"].get<std::int64_t>());
    }
    EXPECT_LT(worst, 1e-9);
    EXPECT_GT(peak_broken, 0) << "the bar breaks, so the comparison covers fracture";
    EXPECT_NE(expected.back()["force_N"][0].get<double>(), 0.0) << "the bar is loaded";

    // Snapshots: those kept from before the checkpoint and the resumed ones, in step order, no
    // duplicates.
    auto snapshots = alice.get(job_path(id) + "/snapshots").json();
    auto reference_snapshots = alice.get(job_path(reference_id) + "/snapshots").json();
    auto steps_of = [](const json& list) {
        std::vector<std::int64_t> steps;
        for (const auto& s : list.contains("items") ? list["items"] : list)
            steps.push_back(s["step"]);
        return steps;
    };
    EXPECT_EQ(steps_of(snapshots), steps_of(reference_snapshots));

    // The event log counts on across the kill and the resume, and says where it resumed.
    auto events = all_events(second.port(), token, id);
    ASSERT_FALSE(events.empty());
    EXPECT_EQ(events.back().event, "end");
    std::int64_t last = 0;
    bool told = false;
    for (const auto& e : events) {
        if (e.event == "end") continue;
        EXPECT_EQ(std::stoll(e.id), last + 1);
        last = std::stoll(e.id);
        if (e.event == "message" && json::parse(e.data).contains("resumed_from_step")) {
            told = true;
            EXPECT_GT(last, last_seq_before_kill);
        }
    }
    EXPECT_TRUE(told) << "a message event names the step it resumed from";
    EXPECT_EQ(second.terminate(), 0);
}

TEST(CheckpointResume, AnUnreadableCheckpointIsSetAsideAndTheJobRunsFromTheStart) {
    constexpr int kSteps = 30000;
    const ScratchStore store("peridynd-badcheckpoint");
    const auto& db = store.db;
    const auto& token = store.alice_token;
    std::int64_t id = 0;
    {
        ServerProcess first(db, kArgs);
        first.start();
        Client alice(first.port(), token);
        id = alice.post("/api/v1/jobs", {{"case", resumable_case(kSteps)}}).json()["id"];
        auto job = wait_for_checkpoint(alice, id, 1);
        ASSERT_EQ(job["state"], "running") << job.dump();
        first.kill9();
    }
    corrupt_checkpoint(db, id);
    ServerProcess second(db, kArgs);
    second.start();
    Client alice(second.port(), token);
    auto job = wait_for_state(alice, id, {"succeeded", "failed", "cancelled"}, 60);
    EXPECT_EQ(job["state"], "succeeded") << job.dump();
    EXPECT_TRUE(job["resumed_from_step"].is_null()) << job.dump();
    EXPECT_EQ(job["summary"]["steps"], kSteps);
    auto curve = alice.get(job_path(id) + "/curve").json()["points"];
    ASSERT_EQ(curve.size(), static_cast<std::size_t>(kSteps / 1000));
    for (std::size_t k = 0; k < curve.size(); ++k) EXPECT_EQ(curve[k]["step"], 1000 * (k + 1));
    EXPECT_NE(second.log().find("unusable"), std::string::npos) << second.log();
    bool told = false;
    for (const auto& e : all_events(second.port(), token, id)) {
        told =
            told || (e.event == "message" && e.data.find("could not be used") != std::string::npos);
    }
    EXPECT_TRUE(told);
    EXPECT_EQ(second.terminate(), 0);
}

TEST(CheckpointResume, SigtermTakesAFinalCheckpointThatTheNextStartContinues) {
    constexpr int kSteps = 30000;
    const ScratchStore store("peridynd-sigterm-checkpoint");
    const auto& db = store.db;
    const auto& token = store.alice_token;
    // No periodic checkpoint within the test: the one stored comes from the shutdown.
    std::vector<std::string> args = {
        "--workers", "1", "--threads", "1", "--progress-interval", "0.1", "--checkpoint-interval",
        "3600"};
    std::int64_t id = 0;
    std::int64_t stored_step = 0;
    {
        ServerProcess first(db, args);
        first.start();
        Client alice(first.port(), token);
        id = alice.post("/api/v1/jobs", {{"case", resumable_case(kSteps)}}).json()["id"];
        auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
        json job;
        while (std::chrono::steady_clock::now() < deadline) {
            job = alice.get(job_path(id)).json();
            if (job["progress"].is_object() && job["progress"]["step"].get<std::int64_t>() >= 5000)
                break;
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
        }
        ASSERT_EQ(job["state"], "running") << job.dump();
        EXPECT_TRUE(job["checkpoint_step"].is_null());
        EXPECT_EQ(first.terminate(), 0) << first.log();
        EXPECT_NE(first.log().find("final checkpoint"), std::string::npos) << first.log();
    }
    {
        sqlite3* h = nullptr;
        ASSERT_EQ(sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
        sqlite3_stmt* st = nullptr;
        sqlite3_prepare_v2(h,
                           "SELECT j.state, c.step FROM jobs j JOIN job_checkpoints c ON c.job_id "
                           "= j.id WHERE j.id = ?",
                           -1, &st, nullptr);
        sqlite3_bind_int64(st, 1, id);
        ASSERT_EQ(sqlite3_step(st), SQLITE_ROW) << "no checkpoint stored at shutdown";
        EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(st, 0)), "queued");
        stored_step = sqlite3_column_int64(st, 1);
        sqlite3_finalize(st);
        sqlite3_close(h);
    }
    EXPECT_GE(stored_step, 5000);
    ServerProcess second(db, args);
    second.start();
    Client alice(second.port(), token);
    auto job = wait_for_state(alice, id, {"succeeded", "failed", "cancelled"}, 60);
    EXPECT_EQ(job["state"], "succeeded") << job.dump();
    EXPECT_EQ(job["resumed_from_step"], stored_step);
    EXPECT_EQ(job["summary"]["steps"], kSteps);
    auto curve = alice.get(job_path(id) + "/curve").json()["points"];
    ASSERT_EQ(curve.size(), static_cast<std::size_t>(kSteps / 1000));
    for (std::size_t k = 0; k < curve.size(); ++k) EXPECT_EQ(curve[k]["step"], 1000 * (k + 1));
    EXPECT_EQ(second.terminate(), 0);
}
