// The process executor against a real peridynd: each job a child
// `peridyn run` in its job folder, followed through its events file. The same
// results as the thread executor; a child killed by SIGSEGV fails its job and
// one killed by SIGKILL is re-queued and resumes, while the server and the
// other jobs carry on; an address-space limit; a cancel that escalates to
// SIGKILL; malformed and truncated output; where a job runs and its place in
// the queue; MPI ranks.
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <thread>

#include "live_server.hpp"

using namespace peridyn::test;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

std::string job_path(std::int64_t id) { return "/api/v1/jobs/" + std::to_string(id); }

std::int64_t submit(const Client& client, const json& document) {
    auto r = client.post("/api/v1/jobs", {{"case", document}});
    EXPECT_EQ(r.status, 202) << r.body;
    return r.status == 202 ? r.json()["id"].get<std::int64_t>() : -1;
}

json long_case(int steps) {
    auto document = test_case("long");
    document["stages"][0]["end"]["steps"] = steps;
    document["outputs"]["curve_every"] = 1000;
    document["outputs"]["snapshot_every"] = 20000;
    return document;
}

// Polls until the running job has a child process (placement.external_id) and
// has reached min_step.
pid_t wait_for_child(const Client& client, std::int64_t id, std::int64_t min_step = 1,
                     double timeout_s = 60) {
    auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    json job;
    while (std::chrono::steady_clock::now() < deadline) {
        job = client.get(job_path(id)).json();
        const auto& p = job["placement"];
        if (job["state"] == "running" && p["external_id"].is_string() &&
            job["progress"].is_object() && job["progress"]["step"].get<std::int64_t>() >= min_step)
            return static_cast<pid_t>(std::stoll(p["external_id"].get<std::string>()));
        if (job["state"] != "running" && job["state"] != "queued") break;
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ADD_FAILURE() << "job " << id << " has no running child at step >= " << min_step
                  << "; last: " << job.dump();
    return -1;
}

bool process_gone(pid_t pid, double timeout_s = 10) {
    auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < deadline) {
        if (kill(pid, 0) != 0 && errno == ESRCH) return true;
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
}

std::vector<std::string> messages(const Client& client, unsigned short port,
                                  const std::string& token, std::int64_t id) {
    (void)client;
    SseClient stream(port, job_path(id) + "/events",
                     {{"Authorization", "Bearer " + token}, {"Last-Event-ID", "0"}});
    std::vector<std::string> out;
    while (auto e = stream.next(5)) {
        if (e->comment) continue;
        if (e->event == "message")
            out.push_back(json::parse(e->data)["message"].get<std::string>());
        if (e->event == "end") break;
    }
    return out;
}

const std::vector<std::string> kProcessArgs = {"--executor",
                                               "process",
                                               "--workers",
                                               "2",
                                               "--threads",
                                               "1",
                                               "--progress-interval",
                                               "0.1",
                                               "--checkpoint-interval",
                                               "0.3",
                                               "--peridyn",
                                               PERIDYN_CLI,
                                               "--kill-grace",
                                               "5"};

class ProcessExecutor : public LiveServer {
protected:
    static void SetUpTestSuite() { start_server(kProcessArgs); }
};

}  // namespace

TEST_F(ProcessExecutor, AJobRunsAsAChildAndStoresWhatTheThreadExecutorStores) {
    auto id = submit(alice(), test_case("quick"));
    auto job = wait_for_state(alice(), id, {"succeeded", "failed"});
    ASSERT_EQ(job["state"], "succeeded") << job.dump();
    EXPECT_EQ(job["placement"]["executor"], "process");
    EXPECT_EQ(job["placement"]["ranks"], 1);
    EXPECT_TRUE(job["placement"]["external_id"].is_string());
    char host[256] = {};
    gethostname(host, sizeof host - 1);
    EXPECT_EQ(job["placement"]["node"], host);
    EXPECT_TRUE(job["queue_position"].is_null());
    auto curve = alice().get(job_path(id) + "/curve").json();
    auto snapshots = alice().get(job_path(id) + "/snapshots").json();
    auto summary = alice().get(job_path(id) + "/summary").json();

    // The same case on the thread executor, one solver thread each: the same numbers.
    ScratchStore scratch("peridynd-thread-ref");
    ServerProcess thread_server(scratch.db, {"--threads", "1"});
    thread_server.start();
    Client reference(thread_server.port(), scratch.alice_token);
    auto ref_id = submit(reference, test_case("quick"));
    auto ref_job = wait_for_state(reference, ref_id, {"succeeded", "failed"});
    ASSERT_EQ(ref_job["state"], "succeeded");
    EXPECT_EQ(ref_job["placement"]["executor"], "thread");
    auto ref_curve = reference.get(job_path(ref_id) + "/curve").json();
    auto ref_snapshots = reference.get(job_path(ref_id) + "/snapshots").json();
    ASSERT_FALSE(curve["points"].empty()) << curve.dump();
    EXPECT_EQ(curve, ref_curve);
    // The same curve in pages: ?after=INDEX&limit=N, next_after saying where the next starts.
    json paged = json::array();
    std::int64_t after = -1;
    for (int pages = 0; pages < 1000; ++pages) {
        auto page =
            alice().get(job_path(id) + "/curve?after=" + std::to_string(after) + "&limit=3").json();
        for (const auto& p : page["points"]) paged.push_back(p);
        if (page["next_after"].is_null()) break;
        EXPECT_EQ(page["points"].size(), 3u);
        after = page["next_after"].get<std::int64_t>();
    }
    EXPECT_EQ(paged, curve["points"]);
    EXPECT_EQ(alice().get(job_path(id) + "/curve?limit=0").status, 400);
    EXPECT_EQ(alice().get(job_path(id) + "/curve?after=x").status, 400);
    EXPECT_EQ(snapshots["items"].size(), ref_snapshots["items"].size())
        << snapshots.dump() << ref_snapshots.dump();
    for (std::size_t k = 0; k < snapshots["items"].size() && k < ref_snapshots["items"].size();
         ++k) {
        EXPECT_EQ(snapshots["items"][k]["step"], ref_snapshots["items"][k]["step"]);
        auto blob = alice().get(job_path(id) + "/snapshots/" + std::to_string(k));
        auto ref_blob = reference.get(job_path(ref_id) + "/snapshots/" + std::to_string(k));
        EXPECT_EQ(blob.status, 200);
        EXPECT_EQ(blob.body, ref_blob.body) << "snapshot " << k;
    }
    auto ref_summary = reference.get(job_path(ref_id) + "/summary").json();
    EXPECT_EQ(summary["max_force_N"], ref_summary["max_force_N"]) << summary.dump();
    EXPECT_EQ(summary["steps"], ref_summary["steps"]);
    EXPECT_EQ(alice().get(job_path(id) + "/vtu").body,
              reference.get(job_path(ref_id) + "/vtu").body);
    EXPECT_EQ(thread_server.terminate(), 0);
    // The child's own outputs are in the job folder.
    EXPECT_TRUE(fs::exists(dir / "jobs" / std::to_string(id) / "summary.json"));
    EXPECT_TRUE(fs::exists(dir / "jobs" / std::to_string(id) / "events.jsonl"));
}

TEST_F(ProcessExecutor, AChildKilledBySigsegvFailsItsJobAndTheOtherJobCarriesOn) {
    auto victim = submit(alice(), long_case(400000));
    auto other = submit(alice(), long_case(30000));
    pid_t pid = wait_for_child(alice(), victim, 500);
    ASSERT_GT(pid, 0);
    {
        // OpenBLAS in the child is held to the job's one thread (it starts one per core).
        std::ifstream in("/proc/" + std::to_string(pid) + "/environ");
        const std::string environment((std::istreambuf_iterator<char>(in)), {});
        EXPECT_NE(environment.find(std::string("OPENBLAS_NUM_THREADS=1") + '\0'),
                  std::string::npos);
    }
    ASSERT_EQ(kill(pid, SIGSEGV), 0);
    auto job = wait_for_state(alice(), victim, {"failed", "succeeded", "cancelled"});
    EXPECT_EQ(job["state"], "failed");
    EXPECT_NE(job["error"].get<std::string>().find("SIGSEGV"), std::string::npos) << job.dump();
    EXPECT_NE(job["error"].get<std::string>().find("at step"), std::string::npos) << job.dump();
    EXPECT_EQ(anonymous().get("/api/v1/health").status, 200);
    auto survivor = wait_for_state(alice(), other, {"succeeded", "failed", "cancelled"}, 120);
    EXPECT_EQ(survivor["state"], "succeeded") << survivor.dump();
}

TEST_F(ProcessExecutor, AChildKilledBySigkillIsRequeuedAndResumesFromItsCheckpoint) {
    auto id = submit(alice(), long_case(60000));
    pid_t pid = wait_for_child(alice(), id, 500);
    ASSERT_GT(pid, 0);
    // Wait for a checkpoint, so the next attempt has one to continue.
    auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    json job;
    while (std::chrono::steady_clock::now() < deadline) {
        job = alice().get(job_path(id)).json();
        if (job["checkpoint_step"].is_number_integer()) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ASSERT_TRUE(job["checkpoint_step"].is_number_integer()) << job.dump();
    ASSERT_EQ(kill(pid, SIGKILL), 0);
    job = wait_for_state(alice(), id, {"succeeded", "failed", "cancelled"}, 120);
    EXPECT_EQ(job["state"], "succeeded") << job.dump();
    EXPECT_EQ(job["attempt"], 2);
    EXPECT_TRUE(job["resumed_from_step"].is_number_integer()) << job.dump();
    bool told = false;
    for (const auto& m : messages(alice(), server->port(), alice_token, id))
        told = told ||
               (m.find("SIGKILL") != std::string::npos && m.find("re-queued") != std::string::npos);
    EXPECT_TRUE(told) << "the job's log says why it ran again";
    // The resumed curve reaches the end of the run, its steps increasing.
    auto points = alice().get(job_path(id) + "/curve").json()["points"];
    ASSERT_FALSE(points.empty());
    for (std::size_t k = 1; k < points.size(); ++k)
        EXPECT_LT(points[k - 1]["step"], points[k]["step"]);
    EXPECT_EQ(points.back()["step"], 60000);
}

TEST_F(ProcessExecutor, CancelStopsTheChild) {
    auto id = submit(alice(), long_case(3000000));
    pid_t pid = wait_for_child(alice(), id, 100);
    ASSERT_GT(pid, 0);
    auto r = alice().post(job_path(id) + "/cancel", json::object());
    EXPECT_EQ(r.status, 202) << r.body;
    auto job = wait_for_state(alice(), id, {"cancelled", "failed", "succeeded"}, 30);
    EXPECT_EQ(job["state"], "cancelled") << job.dump();
    EXPECT_TRUE(process_gone(pid)) << "child " << pid << " still there";
}

TEST_F(ProcessExecutor, PlacementQueuePositionAndMetrics) {
    // Two long jobs fill both workers; the next two wait in order.
    auto a = submit(alice(), long_case(3000000));
    auto b = submit(alice(), long_case(3000000));
    wait_for_child(alice(), a);
    wait_for_child(alice(), b);
    auto c = submit(alice(), test_case("quick"));
    auto d = submit(alice(), test_case("quick"));
    auto jc = alice().get(job_path(c)).json();
    auto jd = alice().get(job_path(d)).json();
    EXPECT_EQ(jc["queue_position"], 1) << jc.dump();
    EXPECT_EQ(jd["queue_position"], 2) << jd.dump();
    EXPECT_TRUE(jc["placement"]["executor"].is_null());
    auto metrics = anonymous().get("/metrics").body;
    EXPECT_NE(metrics.find("peridyn_jobs{executor=\"process\",state=\"running\"} 2"),
              std::string::npos)
        << metrics;
    EXPECT_NE(metrics.find("peridyn_jobs{executor=\"process\",state=\"queued\"} 2"),
              std::string::npos)
        << metrics;
    auto health = anonymous().get("/api/v1/health").json();
    EXPECT_EQ(health["executor"], "process");
    EXPECT_EQ(health["max_ranks"], 1);
    for (auto id : {a, b, c, d}) alice().post(job_path(id) + "/cancel", json::object());
    for (auto id : {a, b, c, d})
        wait_for_state(alice(), id, {"cancelled", "failed", "succeeded"}, 30);
}

TEST_F(ProcessExecutor, ACaseAskingMoreRanksThanAllowedIsRefusedNamingTheField) {
    auto document = test_case("quick");
    document["parallel"] = {{"ranks", 2}};
    auto before = alice().get("/api/v1/jobs").json()["items"].size();
    auto r = alice().post("/api/v1/jobs", {{"case", document}});
    ASSERT_EQ(r.status, 422) << r.body;
    bool named = false;
    const auto body =
        r.json();  // held: a range-for over a member of the temporary r.json() dangles
    for (const auto& e : body["errors"]) named = named || e["path"] == "/parallel/ranks";
    EXPECT_TRUE(named) << r.body;
    EXPECT_EQ(alice().get("/api/v1/jobs").json()["items"].size(), before) << "nothing was queued";
}

// A child under an address-space limit that its case does not fit: the job
// fails with the reason, and the server carries on.
TEST(ProcessExecutorMemory, AChildOutOfMemoryFailsItsJobWithTheReason) {
    ScratchStore scratch("peridynd-oom");
    auto args = kProcessArgs;
    args.insert(args.end(), {"--child-memory-mb", "200"});
    ServerProcess server(scratch.db, args);
    server.start();
    Client client(server.port(), scratch.alice_token);
    // 1,152,000 particles and 67 million bonds: a run of it peaks at 555 MiB resident, and it
    // fails its allocation some 5 s into the set-up. (At 144,000 particles the run peaks at
    // 81 MiB, and fits.) The quick case runs in 80 MiB of address space.
    auto document = long_case(1000);
    document["discretization"]["spacing"] = 0.00005;
    auto id = submit(client, document);
    auto job = wait_for_state(client, id, {"failed", "succeeded", "cancelled"}, 120);
    EXPECT_EQ(job["state"], "failed") << job.dump();
    const auto error = job["error"].is_string() ? job["error"].get<std::string>() : "";
    EXPECT_NE(error.find("out of memory"), std::string::npos) << error;
    EXPECT_NE(error.find("bad_alloc"), std::string::npos) << error;
    EXPECT_EQ(Client(server.port()).get("/api/v1/health").status, 200);
    auto ok = submit(client, test_case("quick"));
    const auto after = wait_for_state(client, ok, {"failed", "succeeded", "cancelled"});
    EXPECT_EQ(after["state"], "succeeded") << after.dump();
    EXPECT_EQ(server.terminate(), 0) << server.log();
}

// A server stopped with SIGTERM sends its children SIGUSR1: each writes a final
// checkpoint and stops, its job goes back to the queue, and the next start
// resumes it from that checkpoint.
TEST(ProcessExecutorShutdown, AJobStoppedByTheShutdownResumesFromItsFinalCheckpoint) {
    ScratchStore scratch("peridynd-process-restart");
    auto args = kProcessArgs;
    for (std::size_t k = 0; k + 1 < args.size(); ++k)
        if (args[k] == "--checkpoint-interval") args[k + 1] = "1000";  // only the final one
    std::int64_t id = -1;
    {
        ServerProcess first(scratch.db, args);
        first.start();
        Client client(first.port(), scratch.alice_token);
        id = submit(client, long_case(40000));
        ASSERT_GT(wait_for_child(client, id, 2000), 0);
        EXPECT_EQ(first.terminate(), 0) << first.log();
        EXPECT_NE(first.log().find("re-queued: server shutting down"), std::string::npos)
            << first.log();
    }
    ServerProcess second(scratch.db, args);
    second.start();
    Client client(second.port(), scratch.alice_token);
    auto job = wait_for_state(client, id, {"succeeded", "failed", "cancelled"}, 120);
    EXPECT_EQ(job["state"], "succeeded") << job.dump();
    EXPECT_EQ(job["attempt"], 2);
    ASSERT_TRUE(job["resumed_from_step"].is_number_integer()) << job.dump();
    EXPECT_GE(job["resumed_from_step"].get<std::int64_t>(), 2000);
    auto points = client.get(job_path(id) + "/curve").json()["points"];
    ASSERT_FALSE(points.empty());
    EXPECT_EQ(points.back()["step"], 40000);
    EXPECT_EQ(second.terminate(), 0) << second.log();
}
