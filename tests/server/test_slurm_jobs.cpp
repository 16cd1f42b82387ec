// Jobs through a real Slurm: the suite starts a one-node cluster on loopback
// (tests/slurm/cluster.sh: munged, slurmctld, slurmd as root, proctrack/linuxproc,
// task/none, select/cons_tres), a peridynd with --executor slurm in front of it,
// and submits, follows, cancels and requeues jobs; at the end it stops the
// daemons it started, by pid. It skips, saying why, only where Slurm cannot
// start (not root, slurm-wlm or munge missing).
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "live_server.hpp"

using namespace peridyn::test;
using nlohmann::json;

namespace {

// Runs a shell command; its exit code and what it printed (stdout and stderr).
int shell(const std::string& command, std::string* output = nullptr) {
    std::string text;
    FILE* p = popen((command + " 2>&1").c_str(), "r");
    if (!p) return -1;
    char buffer[512];
    while (std::fgets(buffer, sizeof buffer, p)) text += buffer;
    int status = pclose(p);
    if (output) *output = text;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string job_path(std::int64_t id) { return "/api/v1/jobs/" + std::to_string(id); }

// The long block pull run for 10^9 steps, a dense curve: hours even at 10^5 steps a
// second, so no machine finishes it while a test watches. A test that must act on a
// running job waits for the event it needs (progress, a checkpoint) and then acts; it
// never relies on the job being slow enough, and it cancels the job when it has seen
// what it came for.
json endless_case() {
    auto document = test_case("long");
    document["stages"][0]["end"]["steps"] = 1'000'000'000;
    document["stages"][0]["max_steps"] = 1'000'000'000;
    document["outputs"]["curve_every"] = 1000;
    document["outputs"]["snapshot_every"] = 20000;
    return document;
}

// Polls the job until pred(job) holds.
template <class Pred>
json wait_for(const Client& client, std::int64_t id, Pred pred, const std::string& what,
              double timeout_s = 120) {
    auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    json job;
    while (std::chrono::steady_clock::now() < deadline) {
        auto r = client.get(job_path(id));
        if (r.status == 200) {
            job = r.json();
            if (pred(job)) return job;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    ADD_FAILURE() << "job " << id << ": " << what << " not seen in " << timeout_s
                  << " s; last: " << job.dump();
    return job;
}

// Polls the job's curve until it holds a point at or past `step`; returns its points.
json curve_through(const Client& client, std::int64_t id, std::int64_t step,
                   double timeout_s = 120) {
    auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    json points = json::array();
    while (std::chrono::steady_clock::now() < deadline) {
        auto r = client.get(job_path(id) + "/curve");
        if (r.status == 200) {
            points = r.json()["points"];
            if (!points.empty() && points.back()["step"].get<std::int64_t>() >= step) return points;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    ADD_FAILURE() << "job " << id << ": no curve point at step " << step << " in " << timeout_s
                  << " s; " << points.size() << " points";
    return points;
}

// The points of `curve` up to and including `step`.
json curve_until(const json& curve, std::int64_t step) {
    json head = json::array();
    for (const auto& p : curve)
        if (p["step"].get<std::int64_t>() <= step) head.push_back(p);
    return head;
}

// Compares two jobs' curves point by point up to `step` (both must reach it): the same
// steps and broken bonds, forces to max_relative_difference (0: bit for bit).
void expect_same_curve_until(const Client& client, std::int64_t id, std::int64_t reference_id,
                             std::int64_t step, double max_relative_difference) {
    const auto curve = curve_until(curve_through(client, id, step), step);
    const auto expected = curve_until(curve_through(client, reference_id, step), step);
    ASSERT_EQ(curve.size(), expected.size());
    ASSERT_GE(expected.size(), static_cast<std::size_t>(step / 1000));
    double worst = 0;
    for (std::size_t k = 0; k < curve.size(); ++k) {
        ASSERT_EQ(curve[k]["step"], expected[k]["step"]) << "point " << k;
        EXPECT_EQ(curve[k]["broken_bonds"], expected[k]["broken_bonds"]) << "point " << k;
        for (std::size_t o = 0; o < expected[k]["force_N"].size(); ++o) {
            double f0 = expected[k]["force_N"][o], f1 = curve[k]["force_N"][o];
            worst = std::max(worst, std::fabs(f1 - f0) / std::max(std::fabs(f0), 1e-30));
        }
    }
    EXPECT_LE(worst, max_relative_difference) << "worst relative force difference to step " << step;
}

// Polls the job until its requeued run has resumed from a checkpoint (or it has ended).
json wait_for_resume(const Client& client, std::int64_t id) {
    return wait_for(
        client, id,
        [](const json& j) {
            return (j["state"] != "running" && j["state"] != "queued") ||
                   j["resumed_from_step"].is_number_integer();
        },
        "the requeued run resuming", 120);
}

// Cancels the job and waits for it to end cancelled.
void cancel_and_wait(const Client& client, std::int64_t id) {
    auto cancel = client.request("POST", job_path(id) + "/cancel");
    EXPECT_EQ(cancel.status, 202) << cancel.body;
    auto job = wait_for_state(client, id, {"succeeded", "failed", "cancelled"}, 60);
    EXPECT_EQ(job["state"], "cancelled") << job.dump();
}

std::string slurm_id_of(const json& job) {
    const auto& p = job["placement"];
    return p.is_object() && p["external_id"].is_string() ? p["external_id"].get<std::string>() : "";
}

}  // namespace

class SlurmJobs : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        cluster_dir = make_temp_dir("peridyn-slurm");
        std::string out;
        const int rc = shell("bash " PERIDYN_SLURM_CLUSTER " start " + cluster_dir.string(), &out);
        if (rc == 2) {
            skip_reason = "Slurm cannot start on this machine: " + out;
            return;
        }
        if (rc != 0) {
            start_error = "tests/slurm/cluster.sh start exited " + std::to_string(rc) + ": " + out;
            return;
        }
        std::cerr << out;
        setenv("SLURM_CONF", (cluster_dir / "slurm.conf").c_str(), 1);
        cluster_up = true;
    }
    static void TearDownTestSuite() {
        if (cluster_up) {
            std::string out;
            EXPECT_EQ(shell("bash " PERIDYN_SLURM_CLUSTER " stop " + cluster_dir.string(), &out), 0)
                << out;
            for (const char* pid_file : {"run/slurmd.pid", "run/slurmctld.pid", "munge/munged.pid"})
                EXPECT_FALSE(std::filesystem::exists(cluster_dir / pid_file))
                    << pid_file << " left behind";
        }
        std::filesystem::remove_all(cluster_dir);
    }
    void SetUp() override {
        if (!skip_reason.empty()) GTEST_SKIP() << skip_reason;
        ASSERT_TRUE(cluster_up) << start_error;
    }
    static std::vector<std::string> server_args() {
        return {"--executor",
                "slurm",
                "--workers",
                "2",
                "--threads",
                "1",
                "--progress-interval",
                "0.1",
                "--checkpoint-interval",
                "0.5",
                "--slurm-poll",
                "0.3",
                "--slurm-time-limit",
                "10"};
    }
    static inline std::filesystem::path cluster_dir;
    static inline bool cluster_up = false;
    static inline std::string skip_reason, start_error;
};

TEST_F(SlurmJobs, AJobRunsAsASlurmBatchJobToItsResult) {
    const ScratchStore store("peridynd-slurm-run");
    ServerProcess server(store.db, server_args());
    server.start();
    Client alice(server.port(), store.alice_token);
    auto r = alice.post("/api/v1/jobs", {{"case", smoke_case()}});
    ASSERT_EQ(r.status, 202) << r.body;
    const std::int64_t id = r.json()["id"];
    auto job = wait_for_state(alice, id, {"succeeded", "failed", "cancelled"}, 120);
    ASSERT_EQ(job["state"], "succeeded") << job.dump() << server.log();
    EXPECT_EQ(job["placement"]["executor"], "slurm") << job.dump();
    const std::string slurm_id = slurm_id_of(job);
    ASSERT_FALSE(slurm_id.empty()) << job.dump();
    EXPECT_EQ(job["placement"]["external_state"], "COMPLETED") << job.dump();
    EXPECT_EQ(job["placement"]["node"], "localhost") << job.dump();
    EXPECT_GT(job["summary"]["steps"].get<std::int64_t>(), 0) << job.dump();
    auto curve = alice.get(job_path(id) + "/curve").json()["points"];
    EXPECT_FALSE(curve.empty());

    // Slurm agrees, and ran the script the server wrote in the job folder.
    std::string out;
    ASSERT_EQ(shell("squeue --noheader --states=all --jobs=" + slurm_id + " --format=%T", &out), 0)
        << out;
    EXPECT_EQ(out, "COMPLETED\n");
    const auto folder = store.dir / "jobs" / std::to_string(id);
    EXPECT_TRUE(std::filesystem::exists(folder / "job.sbatch"));
    EXPECT_TRUE(std::filesystem::exists(folder / "run-0" / "events.jsonl"));
    EXPECT_EQ(server.terminate(), 0) << server.log();
}

TEST_F(SlurmJobs, CancelIsScancelAndTheJobEndsCancelled) {
    const ScratchStore store("peridynd-slurm-cancel");
    ServerProcess server(store.db, server_args());
    server.start();
    Client alice(server.port(), store.alice_token);
    auto r = alice.post("/api/v1/jobs", {{"case", endless_case()}});
    ASSERT_EQ(r.status, 202) << r.body;
    const std::int64_t id = r.json()["id"];
    auto job = wait_for(
        alice, id,
        [](const json& j) {
            return j["state"] != "running" && j["state"] != "queued"
                       ? true
                       : j["progress"].is_object() && j["progress"]["step"].get<std::int64_t>() > 0;
        },
        "progress from the Slurm job");
    ASSERT_EQ(job["state"], "running") << job.dump() << server.log();
    EXPECT_EQ(job["placement"]["external_state"], "RUNNING") << job.dump();
    const std::string slurm_id = slurm_id_of(job);
    ASSERT_FALSE(slurm_id.empty());

    auto cancel = alice.request("POST", job_path(id) + "/cancel");
    EXPECT_EQ(cancel.status, 202) << cancel.body;
    job = wait_for_state(alice, id, {"succeeded", "failed", "cancelled"}, 60);
    EXPECT_EQ(job["state"], "cancelled") << job.dump() << server.log();
    std::string out;
    ASSERT_EQ(shell("squeue --noheader --states=all --jobs=" + slurm_id + " --format=%T", &out), 0)
        << out;
    // The run stopped on scancel's SIGTERM and wrote its end line; Slurm saw the batch
    // script end non-zero or the job cancelled, never completed.
    EXPECT_TRUE(out == "CANCELLED\n" || out == "FAILED\n") << out;
    EXPECT_EQ(server.terminate(), 0) << server.log();
}

TEST_F(SlurmJobs, AJobRequeuedBySlurmMidRunResumesOnTheUninterruptedCurve) {
    const ScratchStore store("peridynd-slurm-requeue");
    ServerProcess server(store.db, server_args());
    server.start();
    Client alice(server.port(), store.alice_token);
    const auto document = endless_case();
    auto r = alice.post("/api/v1/jobs", {{"case", document}});
    ASSERT_EQ(r.status, 202) << r.body;
    const std::int64_t id = r.json()["id"];
    auto job = wait_for(
        alice, id,
        [](const json& j) {
            return (j["state"] != "running" && j["state"] != "queued") ||
                   (j["checkpoint_step"].is_number_integer() &&
                    j["checkpoint_step"].get<std::int64_t>() >= 21000);
        },
        "a checkpoint past step 21000");
    ASSERT_EQ(job["state"], "running") << job.dump() << server.log();
    const std::int64_t checkpoint_step = job["checkpoint_step"];
    const std::string slurm_id = slurm_id_of(job);
    ASSERT_FALSE(slurm_id.empty());

    // What a lost node does: Slurm puts the running job back in its queue.
    std::string out;
    ASSERT_EQ(shell("scontrol requeue " + slurm_id, &out), 0) << out;
    job = wait_for(
        alice, id, [](const json& j) { return j["placement"]["external_state"] == "PENDING"; },
        "the Slurm job pending again", 60);
    // A requeued job waits two minutes before it is eligible; let it start now.
    ASSERT_EQ(shell("scontrol update jobid=" + slurm_id + " StartTime=now", &out), 0) << out;

    // The reference: the same case, uninterrupted, through the same Slurm (the node
    // has two CPUs: both run at once).
    r = alice.post("/api/v1/jobs", {{"case", document}});
    ASSERT_EQ(r.status, 202) << r.body;
    const std::int64_t reference_id = r.json()["id"];

    auto resumed = wait_for_resume(alice, id);
    ASSERT_EQ(resumed["state"], "running") << resumed.dump() << server.log();
    EXPECT_EQ(resumed["placement"]["external_id"], slurm_id) << "the same Slurm job ran again";
    EXPECT_GE(resumed["resumed_from_step"].get<std::int64_t>(), checkpoint_step);
    // Past the resume by ten curve points: the curve before the requeue, the stretch
    // the resumed run recomputed and what it added after all equal the reference's.
    const std::int64_t compared_to = resumed["resumed_from_step"].get<std::int64_t>() + 10000;
    expect_same_curve_until(alice, id, reference_id, compared_to, 1e-9);
    EXPECT_TRUE(alice.get(job_path(reference_id)).json()["resumed_from_step"].is_null());
    ASSERT_EQ(shell("scontrol show job " + slurm_id + " | grep -o 'Restarts=[0-9]*'", &out), 0)
        << out;
    EXPECT_EQ(out, "Restarts=1\n");
    EXPECT_TRUE(std::filesystem::exists(store.dir / "jobs" / std::to_string(id) / "run-1" /
                                        "events.jsonl"));
    cancel_and_wait(alice, id);
    cancel_and_wait(alice, reference_id);
    EXPECT_EQ(server.terminate(), 0) << server.log();
}

TEST_F(SlurmJobs, SlurmRefusingTheJobFailsItWithSlurmsReason) {
    const ScratchStore store("peridynd-slurm-refused");
    auto args = server_args();
    args.insert(args.end(), {"--slurm-partition", "nosuchpartition"});
    ServerProcess server(store.db, args);
    server.start();
    Client alice(server.port(), store.alice_token);
    auto r = alice.post("/api/v1/jobs", {{"case", smoke_case()}});
    ASSERT_EQ(r.status, 202) << r.body;
    auto job = wait_for_state(alice, r.json()["id"], {"succeeded", "failed", "cancelled"}, 60);
    EXPECT_EQ(job["state"], "failed");
    const std::string error = job["error"].is_string() ? job["error"].get<std::string>() : "";
    EXPECT_NE(error.find("Slurm refused the job"), std::string::npos) << job.dump();
    EXPECT_NE(error.find("Invalid partition name specified"), std::string::npos) << job.dump();
    EXPECT_EQ(server.terminate(), 0) << server.log();
}

TEST_F(SlurmJobs, AServerShutdownStopsTheSlurmJobAndTheNextStartResumesIt) {
    const ScratchStore store("peridynd-slurm-shutdown");
    std::int64_t id = 0, checkpoint_step = 0;
    std::string first_slurm_id;
    {
        ServerProcess first(store.db, server_args());
        first.start();
        Client alice(first.port(), store.alice_token);
        auto r = alice.post("/api/v1/jobs", {{"case", endless_case()}});
        ASSERT_EQ(r.status, 202) << r.body;
        id = r.json()["id"];
        auto job = wait_for(
            alice, id,
            [](const json& j) {
                return (j["state"] != "running" && j["state"] != "queued") ||
                       (j["checkpoint_step"].is_number_integer() &&
                        j["checkpoint_step"].get<std::int64_t>() >= 10000);
            },
            "a checkpoint past step 10000");
        ASSERT_EQ(job["state"], "running") << job.dump() << first.log();
        checkpoint_step = job["checkpoint_step"];
        first_slurm_id = slurm_id_of(job);
        EXPECT_EQ(first.terminate(60), 0) << first.log();
        // scancel --signal=USR1: the run wrote a final checkpoint and stopped; the job is queued.
    }
    std::string out;
    ASSERT_EQ(
        shell("squeue --noheader --states=all --jobs=" + first_slurm_id + " --format=%T", &out), 0)
        << out;
    EXPECT_NE(out, "RUNNING\n") << "the Slurm job outlived the server";
    EXPECT_NE(out, "PENDING\n") << "the Slurm job outlived the server";

    ServerProcess second(store.db, server_args());
    second.start();
    Client alice(second.port(), store.alice_token);
    auto job = wait_for(
        alice, id,
        [](const json& j) {
            return (j["state"] != "running" && j["state"] != "queued") ||
                   (j["resumed_from_step"].is_number_integer() && j["progress"].is_object() &&
                    j["progress"]["step"].get<std::int64_t>() >
                        j["resumed_from_step"].get<std::int64_t>() + 5000);
        },
        "the next attempt running on from its checkpoint", 120);
    ASSERT_EQ(job["state"], "running") << job.dump() << second.log();
    EXPECT_EQ(job["attempt"], 2);
    EXPECT_NE(slurm_id_of(job), first_slurm_id) << "a new Slurm job for the new attempt";
    EXPECT_GE(job["resumed_from_step"].get<std::int64_t>(), checkpoint_step);
    // One curve across both attempts: every point once, none missing where they meet.
    auto curve = alice.get(job_path(id) + "/curve").json()["points"];
    ASSERT_GT(curve.size(), 1u);
    for (std::size_t k = 1; k < curve.size(); ++k)
        ASSERT_EQ(curve[k]["step"].get<std::int64_t>() - curve[k - 1]["step"].get<std::int64_t>(),
                  1000)
            << "points " << k - 1 << " and " << k;
    EXPECT_GE(curve.back()["step"].get<std::int64_t>(),
              job["resumed_from_step"].get<std::int64_t>());
    cancel_and_wait(alice, id);
    EXPECT_EQ(second.terminate(), 0) << second.log();
}

TEST_F(SlurmJobs, AGarbledSqueueAnswerChangesNothingThenFailsTheJobNamingTheField) {
    const ScratchStore store("peridynd-slurm-garbage");
    // Slurm's own commands, but a squeue that answers in the wrong format.
    const auto bin = store.dir / "bin";
    std::filesystem::create_directories(bin);
    std::string out;
    for (const char* name : {"sbatch", "sacct", "scancel"}) {
        ASSERT_EQ(
            shell("ln -s \"$(command -v " + std::string(name) + ")\" " + (bin / name).string(),
                  &out),
            0)
            << out;
    }
    {
        std::ofstream squeue(bin / "squeue");
        squeue << "#!/bin/sh\necho 'JOBID PARTITION NAME USER ST TIME NODES'\n";
    }
    std::filesystem::permissions(bin / "squeue", std::filesystem::perms::owner_all);
    auto args = server_args();
    args.insert(args.end(), {"--slurm-bin", bin.string(), "--slurm-forget-after", "4"});
    ServerProcess server(store.db, args);
    server.start();
    Client alice(server.port(), store.alice_token);
    auto r = alice.post("/api/v1/jobs", {{"case", endless_case()}});
    ASSERT_EQ(r.status, 202) << r.body;
    const std::int64_t id = r.json()["id"];
    auto job = wait_for(
        alice, id, [](const json& j) { return j["state"] != "queued" && !slurm_id_of(j).empty(); },
        "submitted");
    const std::string slurm_id = slurm_id_of(job);
    // While squeue talks nonsense the job stays as it was submitted.
    std::this_thread::sleep_for(std::chrono::seconds(2));
    job = alice.get(job_path(id)).json();
    EXPECT_EQ(job["state"], "running") << job.dump();
    EXPECT_EQ(job["placement"]["external_state"], "PENDING") << job.dump();
    job = wait_for_state(alice, id, {"succeeded", "failed", "cancelled"}, 60);
    EXPECT_EQ(job["state"], "failed") << job.dump();
    const std::string error = job["error"].is_string() ? job["error"].get<std::string>() : "";
    EXPECT_NE(
        error.find(
            "squeue line 1: 'JOBID PARTITION NAME USER ST TIME NODES' has 1 field; expected 4"),
        std::string::npos)
        << error;
    EXPECT_EQ(server.terminate(), 0) << server.log();
    // The Slurm job the server gave up on is not left running.
    shell("scancel " + slurm_id);
}

TEST_F(SlurmJobs, ANodeThatFailsMidRunHasSlurmRequeueTheJobAndItResumes) {
    const ScratchStore store("peridynd-slurm-nodefail");
    ServerProcess server(store.db, server_args());
    server.start();
    Client alice(server.port(), store.alice_token);
    const auto document = endless_case();
    auto r = alice.post("/api/v1/jobs", {{"case", document}});
    ASSERT_EQ(r.status, 202) << r.body;
    const std::int64_t id = r.json()["id"];
    auto job = wait_for(
        alice, id,
        [](const json& j) {
            return (j["state"] != "running" && j["state"] != "queued") ||
                   (j["checkpoint_step"].is_number_integer() &&
                    j["checkpoint_step"].get<std::int64_t>() >= 21000);
        },
        "a checkpoint past step 21000");
    ASSERT_EQ(job["state"], "running") << job.dump() << server.log();
    const std::int64_t checkpoint_step = job["checkpoint_step"];
    const std::string slurm_id = slurm_id_of(job);
    ASSERT_FALSE(slurm_id.empty());

    // The node dies: its slurmd, the job's step daemons and the run, all at once (all
    // started by this test's cluster; the run is named by this test's job folder).
    // "run-[0]": a pattern that does not match the shell that runs pgrep.
    const std::string run = (store.dir / "jobs" / std::to_string(id) / "run-[0]").string();
    std::string out;
    ASSERT_EQ(
        shell("kill -9 $(cat " + (cluster_dir / "run/slurmd.pid").string() +
                  ") $(pgrep -f 'slurmstepd: \\[" + slurm_id + "\\.') $(pgrep -f '" + run + "')",
              &out),
        0)
        << out;
    // slurmctld notices after SlurmdTimeout (30 s): NODE_FAIL, and --requeue puts the job back.
    job = wait_for(
        alice, id, [](const json& j) { return j["placement"]["external_state"] == "PENDING"; },
        "the Slurm job requeued after the node failure", 120);
    ASSERT_EQ(shell("scontrol show job " + slurm_id + " | grep -o 'Restarts=[0-9]*'", &out), 0)
        << out;
    EXPECT_EQ(out, "Restarts=1\n");
    // The node comes back (cluster.sh start restarts only the daemon that is gone).
    ASSERT_EQ(shell("bash " PERIDYN_SLURM_CLUSTER " start " + cluster_dir.string(), &out), 0)
        << out;
    // slurmctld 22.05.8 was seen to crash (a segfault in its RPC thread) when the job was
    // allocated within a second of the node's return; give the registration time.
    std::this_thread::sleep_for(std::chrono::seconds(5));
    ASSERT_EQ(shell("scontrol update jobid=" + slurm_id + " StartTime=now", &out), 0) << out;
    job = wait_for(
        alice, id, [](const json& j) { return j["placement"]["external_state"] != "PENDING"; },
        "the Slurm job running again", 120);

    r = alice.post("/api/v1/jobs", {{"case", document}});
    ASSERT_EQ(r.status, 202) << r.body;
    const std::int64_t reference_id = r.json()["id"];
    auto resumed = wait_for_resume(alice, id);
    ASSERT_EQ(resumed["state"], "running") << resumed.dump() << server.log();
    EXPECT_EQ(resumed["attempt"], 1) << "Slurm requeued it, not the server";
    EXPECT_GE(resumed["resumed_from_step"].get<std::int64_t>(), checkpoint_step);
    // The run was killed between checkpoints: the stretch it redoes matches bit for bit.
    expect_same_curve_until(alice, id, reference_id,
                            resumed["resumed_from_step"].get<std::int64_t>() + 10000, 0.0);
    cancel_and_wait(alice, id);
    cancel_and_wait(alice, reference_id);
    EXPECT_EQ(server.terminate(), 0) << server.log();
}
