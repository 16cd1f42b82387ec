// The Slurm commands' answers as an input boundary (slurm_answers.hpp), read
// from answers captured on the test cluster (tests/slurm/answers/), and the
// sbatch submission a job becomes (slurm_script.hpp).
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "executors/slurm/slurm_answers.hpp"
#include "executors/slurm/slurm_commands.hpp"
#include "executors/slurm/slurm_script.hpp"

using namespace peridyn::server;

namespace {

std::string captured(const std::string& name) {
    std::ifstream in(std::string(PERIDYN_SLURM_ANSWERS) + "/" + name, std::ios::binary);
    EXPECT_TRUE(in) << "no captured answer " << name;
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

// The message of the SlurmAnswerError f throws ("" when it throws none).
template <class F>
std::string answer_error(F f) {
    try {
        f();
    } catch (const SlurmAnswerError& e) {
        return e.what();
    }
    return "";
}

bool contains(const std::string& text, const std::string& part) {
    return text.find(part) != std::string::npos;
}

}  // namespace

TEST(SlurmAnswers, SbatchParsableGivesTheJobId) {
    EXPECT_EQ(parse_sbatch_job_id(captured("sbatch-parsable.txt")), 8);
    EXPECT_EQ(parse_sbatch_job_id("123;cluster-a\n"), 123);  // a multi-cluster set-up
}

TEST(SlurmAnswers, SbatchGarbageIsRefusedNamingWhatWasWrong) {
    EXPECT_TRUE(contains(answer_error([] { parse_sbatch_job_id(""); }), "empty answer"));
    EXPECT_TRUE(contains(answer_error([] { parse_sbatch_job_id("Submitted batch job 12\n"); }),
                         "'Submitted batch job 12' is not a positive integer"));
    EXPECT_TRUE(contains(answer_error([] { parse_sbatch_job_id("12\n13\n"); }), "2 lines"));
    EXPECT_TRUE(contains(answer_error([] { parse_sbatch_job_id("0\n"); }),
                         "'0' is not a positive integer"));
    EXPECT_TRUE(
        contains(answer_error([] { parse_sbatch_job_id("-4\n"); }), "not a positive integer"));
    EXPECT_TRUE(contains(answer_error([] { parse_sbatch_job_id("99999999999999999999999\n"); }),
                         "not a positive integer"));
    EXPECT_TRUE(
        contains(answer_error([] { parse_sbatch_job_id("12;a;b\n"); }), "'<job id>[;<cluster>]'"));
}

TEST(SlurmAnswers, SqueueCapturedStatesMapToJobStates) {
    struct Expect {
        const char* file;
        std::int64_t id;
        SlurmState state;
        const char* job_state;
        const char* nodes;
        const char* reason;
    };
    const Expect cases[] = {
        {"squeue-pending.txt", 10, SlurmState::pending, "queued", "", "Resources"},
        {"squeue-running.txt", 9, SlurmState::running, "running", "localhost", "None"},
        {"squeue-completing.txt", 9, SlurmState::completing, "running", "localhost", "None"},
        {"squeue-requeued-pending.txt", 9, SlurmState::pending, "queued", "", "BeginTime"},
        {"squeue-requeue-hold.txt", 5, SlurmState::pending, "queued", "",
         "job requeued in held state"},
        {"squeue-completed.txt", 6, SlurmState::completed, "succeeded", "localhost", "None"},
        {"squeue-failed.txt", 2, SlurmState::failed, "failed", "localhost", "NonZeroExitCode"},
        {"squeue-cancelled.txt", 1, SlurmState::cancelled, "cancelled", "localhost", "None"},
        {"squeue-timeout.txt", 3, SlurmState::timeout, "failed", "localhost", "TimeLimit"},
    };
    for (const auto& c : cases) {
        SCOPED_TRACE(c.file);
        auto s = parse_squeue(captured(c.file), c.id);
        ASSERT_TRUE(s);
        EXPECT_EQ(s->job_id, c.id);
        EXPECT_EQ(s->state, c.state);
        EXPECT_STREQ(job_state_of(phase_of(s->state)), c.job_state);
        EXPECT_EQ(s->nodes, c.nodes);
        EXPECT_EQ(s->reason, c.reason);
    }
}

TEST(SlurmAnswers, SqueueWithNoLineIsNotListed) {
    EXPECT_FALSE(parse_squeue("", 4));
    EXPECT_FALSE(parse_squeue("\n", 4));
    // squeue says this on stderr with exit code 1; SlurmCommands reads it as
    // "not listed". As a standard output it would be garbage.
    EXPECT_TRUE(contains(answer_error([] { parse_squeue(captured("squeue-unknown-id.txt"), 4); }),
                         "has 1 field;"));
}

TEST(SlurmAnswers, SqueueGarbageIsRefusedNamingTheField) {
    EXPECT_TRUE(contains(answer_error([] { parse_squeue("9|RUNNING|localhost\n", 9); }),
                         "squeue line 1: '9|RUNNING|localhost' has 3 fields; expected 4"));
    EXPECT_TRUE(contains(answer_error([] { parse_squeue("9|WALKING|localhost|None\n", 9); }),
                         "field 2 (state 'WALKING' is not a Slurm job state)"));
    EXPECT_TRUE(contains(answer_error([] { parse_squeue("x9|RUNNING|localhost|None\n", 9); }),
                         "field 1 (job id) 'x9' is not a positive integer"));
    EXPECT_TRUE(contains(answer_error([] { parse_squeue("10|RUNNING|localhost|None\n", 9); }),
                         "field 1 (job id) is 10, not the job asked for (9)"));
    EXPECT_TRUE(
        contains(answer_error([] { parse_squeue("9|RUNNING|a|None\n9|RUNNING|a|None\n", 9); }),
                 "2 lines for job 9"));
    EXPECT_TRUE(contains(answer_error([] { parse_squeue("9|running|localhost|None\n", 9); }),
                         "state 'running' is not a Slurm job state"));
    // Control characters are not echoed into the error as they are.
    auto e = answer_error([] { parse_squeue(std::string("9|RUN\x1b[2JNING|a|b\n"), 9); });
    EXPECT_TRUE(contains(e, "'RUN?[2JNING'")) << e;
}

TEST(SlurmAnswers, EveryStateNameRoundTripsAndHasAPhase) {
    const char* names[] = {
        "PENDING",       "CONFIGURING",   "RUNNING",   "COMPLETING", "SUSPENDED",    "STOPPED",
        "SIGNALING",     "STAGE_OUT",     "RESIZING",  "REQUEUED",   "REQUEUE_HOLD", "REQUEUE_FED",
        "RESV_DEL_HOLD", "COMPLETED",     "FAILED",    "CANCELLED",  "TIMEOUT",      "NODE_FAIL",
        "PREEMPTED",     "OUT_OF_MEMORY", "BOOT_FAIL", "DEADLINE",   "SPECIAL_EXIT", "REVOKED"};
    for (const char* n : names) {
        SCOPED_TRACE(n);
        EXPECT_STREQ(slurm_state_name(parse_slurm_state(n)), n);
    }
    EXPECT_EQ(phase_of(SlurmState::requeued), SlurmPhase::waiting);
    EXPECT_EQ(phase_of(SlurmState::node_fail), SlurmPhase::lost);
    EXPECT_EQ(phase_of(SlurmState::preempted), SlurmPhase::lost);
    EXPECT_STREQ(job_state_of(SlurmPhase::lost), "queued");
    EXPECT_EQ(phase_of(SlurmState::out_of_memory), SlurmPhase::failed);
    EXPECT_TRUE(contains(describe(SlurmState::out_of_memory), "ran out of memory"));
    EXPECT_TRUE(contains(describe(SlurmState::timeout), "time limit"));
    EXPECT_EQ(parse_slurm_state("CANCELLED by 1000"), SlurmState::cancelled);
    EXPECT_TRUE(
        contains(answer_error([] { parse_slurm_state("RUNNING by 0"); }), "not a Slurm job state"));
    EXPECT_TRUE(contains(answer_error([] { parse_slurm_state(""); }), "state '' is not"));
}

// sacct --noheader --parsable2 --format=JobIDRaw,State,ExitCode,NodeList, in
// the documented format (no slurmdbd on the test cluster to capture it from).
TEST(SlurmAnswers, SacctReadsTheJobLineAndSkipsItsSteps) {
    auto s = parse_sacct(
        "4242|OUT_OF_MEMORY|0:125|node07\n4242.batch|OUT_OF_MEMORY|0:125|node07\n4242.extern|"
        "COMPLETED|0:0|node07\n",
        4242);
    ASSERT_TRUE(s);
    EXPECT_EQ(s->state, SlurmState::out_of_memory);
    EXPECT_EQ(s->exit_code, 0);
    EXPECT_EQ(s->exit_signal, 125);
    EXPECT_EQ(s->nodes, "node07");
    s = parse_sacct("17|CANCELLED by 1000|0:15|None assigned\n", 17);
    ASSERT_TRUE(s);
    EXPECT_EQ(s->state, SlurmState::cancelled);
    EXPECT_EQ(s->nodes, "");
    s = parse_sacct("18|NODE_FAIL|1:0|node01\n18.batch|CANCELLED|0:9|node01\n", 18);
    ASSERT_TRUE(s);
    EXPECT_STREQ(job_state_of(phase_of(s->state)), "queued");
    EXPECT_FALSE(parse_sacct("", 18));
    EXPECT_FALSE(parse_sacct("18.batch|COMPLETED|0:0|n\n", 18));  // steps only: no job line
}

TEST(SlurmAnswers, SacctGarbageIsRefusedNamingTheLineAndField) {
    EXPECT_TRUE(contains(answer_error([] { parse_sacct("18|COMPLETED|0:0\n", 18); }),
                         "sacct line 1: '18|COMPLETED|0:0' has 3 fields; expected 4"));
    EXPECT_TRUE(
        contains(answer_error([] { parse_sacct("18|COMPLETED|0:0|n\n18|FAILED|1:0|n\n", 18); }),
                 "sacct line 2: a second line for job 18"));
    EXPECT_TRUE(contains(answer_error([] { parse_sacct("18|COMPLETED|zero|n\n", 18); }),
                         "field 3 (ExitCode) 'zero' is not '<code>:<signal>'"));
    EXPECT_TRUE(contains(answer_error([] { parse_sacct("18|DONE|0:0|n\n", 18); }),
                         "sacct line 1: field 2 (state 'DONE' is not a Slurm job state)"));
    EXPECT_TRUE(
        contains(answer_error([] { parse_sacct("18|COMPLETED|0:0|n\n19|COMPLETED|0:0|n\n", 18); }),
                 "sacct line 2: field 1 (JobIDRaw) is job 19, not the job asked for (18)"));
    EXPECT_TRUE(contains(answer_error([] { parse_sacct("abc|COMPLETED|0:0|n\n", 18); }),
                         "field 1 (JobIDRaw) 'abc' is not a job id"));
}

namespace {

SbatchRequest request() {
    SbatchRequest r;
    r.job_id = 42;
    r.folder = "/shared/peridyn/jobs/42";
    r.peridyn = "/opt/peridyn/bin/peridyn";
    r.ranks = 4;
    r.threads = 2;
    r.memory_mb = 3000;
    r.time_limit_min = 90;
    r.partition = "compute";
    r.account = "fracture-lab";
    r.sbatch_args = {"--qos=long"};
    r.srun_args = {"--mpi=pmix"};
    r.checkpoint_interval_s = 30;
    r.max_particles = 2000000;
    return r;
}

bool has_argument(const std::vector<std::string>& args, const std::string& a) {
    for (const auto& x : args)
        if (x == a) return true;
    return false;
}

}  // namespace

TEST(SlurmScript, SbatchOptionsComeFromTheConfigurationAndTheCase) {
    auto args = sbatch_arguments(request(), "/shared/peridyn/jobs/42/job.sbatch");
    for (const char* a :
         {"--parsable", "--job-name=peridyn-42", "--chdir=/shared/peridyn/jobs/42", "--requeue",
          "--ntasks=4", "--cpus-per-task=2", "--mem=3000M", "--time=90", "--partition=compute",
          "--account=fracture-lab", "--qos=long", "--open-mode=append",
          "--error=/shared/peridyn/jobs/42/stderr.log"})
        EXPECT_TRUE(has_argument(args, a)) << a;
    EXPECT_EQ(args.back(), "/shared/peridyn/jobs/42/job.sbatch");

    auto plain = request();
    plain.time_limit_min = 0;
    plain.partition.clear();
    plain.account.clear();
    plain.sbatch_args.clear();
    args = sbatch_arguments(plain, "/j/job.sbatch");
    for (const auto& a : args) {
        EXPECT_NE(a.rfind("--time", 0), 0u) << a;
        EXPECT_NE(a.rfind("--partition", 0), 0u) << a;
        EXPECT_NE(a.rfind("--account", 0), 0u) << a;
    }
}

TEST(SlurmScript, TheScriptStartsTheRanksWithSrunAndResumes) {
    const std::string s = sbatch_script(request());
    EXPECT_EQ(s.rfind("#!/bin/bash\n", 0), 0u);
    EXPECT_TRUE(contains(s, "job_folder='/shared/peridyn/jobs/42'"));
    EXPECT_TRUE(contains(s, "run_folder=\"$job_folder/run-$run\""));
    EXPECT_TRUE(contains(s, "run=${SLURM_RESTART_COUNT:-0}"));
    EXPECT_TRUE(contains(
        s,
        "exec srun --ntasks=4 --cpus-per-task=2 '--mpi=pmix' '/opt/peridyn/bin/peridyn' run "
        "\"$job_folder/case.json\" --out \"$run_folder\" --events \"$run_folder/events.jsonl\" "
        "--quiet --threads 2 --max-particles 2000000 --checkpoint-interval 30 \"${resume[@]}\""))
        << s;
    EXPECT_TRUE(contains(s, "export OPENBLAS_NUM_THREADS=\"${OPENBLAS_NUM_THREADS:-2}\"\n")) << s;
    EXPECT_TRUE(contains(s, "resume=(--resume \"$job_folder/resume.pdckpt\")"));
    EXPECT_TRUE(contains(s, "checkpoint_[0-9]*\\.pdckpt"));
    EXPECT_TRUE(contains(s, "shared with the server"));
}

TEST(SlurmScript, PathsAreQuotedForTheShell) {
    auto r = request();
    r.folder = "/shared/it's here/42";
    const std::string s = sbatch_script(r);
    EXPECT_TRUE(contains(s, "job_folder='/shared/it'\\''s here/42'")) << s;
    EXPECT_EQ(shell_quote("a b"), "'a b'");
    EXPECT_EQ(shell_quote("$(rm -rf /)"), "'$(rm -rf /)'");
}

TEST(SlurmScript, MemoryFollowsTheCaseEstimate) {
    SlurmConfig c;  // x1.5 + 256 MiB, at least 512 MiB
    EXPECT_EQ(slurm_memory_mb(0, c), 512);
    EXPECT_EQ(slurm_memory_mb(1024LL * 1024 * 1024, c), 1536 + 256);
    EXPECT_EQ(slurm_memory_mb(1, c), 512);
    c.memory_min_mb = 1;
    EXPECT_EQ(slurm_memory_mb(1, c), 1 + 256);  // rounded up to a whole MiB
    c.memory_max_mb = 1000;
    try {
        slurm_memory_mb(1024LL * 1024 * 1024, c);
        ADD_FAILURE() << "no error above --slurm-memory-max-mb";
    } catch (const std::invalid_argument& e) {
        EXPECT_TRUE(contains(e.what(), "1792 MiB")) << e.what();
        EXPECT_TRUE(contains(e.what(), "--slurm-memory-max-mb 1000")) << e.what();
    }
}

TEST(SlurmScript, TheScriptIsValidBash) {
    auto r = request();
    r.folder = "/shared/it's here/42";
    const std::string path = ::testing::TempDir() + "/peridyn-test-job.sbatch";
    {
        std::ofstream out(path);
        out << sbatch_script(r);
    }
    EXPECT_EQ(std::system(("bash -n '" + path + "'").c_str()), 0);
    std::remove(path.c_str());
}

namespace {

// A folder of stand-ins for the Slurm commands, each a shell script.
struct FakeSlurm {
    explicit FakeSlurm(const std::string& name)
        : dir(std::filesystem::path(::testing::TempDir()) / name) {
        std::filesystem::remove_all(dir);
        std::filesystem::create_directories(dir);
        for (const char* c : {"sbatch", "squeue", "sacct", "scancel"}) write(c, "exit 0");
    }
    ~FakeSlurm() { std::filesystem::remove_all(dir); }
    void write(const std::string& command, const std::string& body) const {
        std::ofstream(dir / command) << "#!/bin/sh\n" << body << "\n";
        std::filesystem::permissions(dir / command, std::filesystem::perms::owner_all);
    }
    SlurmConfig config() const {
        SlurmConfig c;
        c.bin_dir = dir.string();
        c.command_timeout_s = 1;
        return c;
    }
    std::filesystem::path dir;
};

}  // namespace

TEST(SlurmCommands, MissingCommandsAreNamed) {
    FakeSlurm fake("peridyn-fake-slurm-missing");
    std::filesystem::remove(fake.dir / "sacct");
    std::filesystem::remove(fake.dir / "scancel");
    const auto config = fake.config();
    try {
        SlurmCommands commands(config);
        ADD_FAILURE() << "no error for missing commands";
    } catch (const std::invalid_argument& e) {
        EXPECT_TRUE(contains(e.what(), "sacct, scancel not found in --slurm-bin")) << e.what();
    }
}

TEST(SlurmCommands, SbatchRefusalsAndGarbageAreErrorsWithSlurmsWords) {
    FakeSlurm fake("peridyn-fake-slurm-sbatch");
    const auto config = fake.config();
    SlurmCommands commands(config);
    fake.write("sbatch", "echo 'Submitted batch job 5'");
    try {
        commands.submit({"job.sbatch"});
        ADD_FAILURE() << "accepted a non --parsable answer";
    } catch (const SlurmAnswerError& e) {
        EXPECT_TRUE(contains(e.what(), "'Submitted batch job 5' is not a positive integer"))
            << e.what();
    }
    fake.write(
        "sbatch",
        "echo 'sbatch: error: Batch job submission failed: Invalid account or account/partition "
        "combination specified' >&2; exit 1");
    try {
        commands.submit({"job.sbatch"});
        ADD_FAILURE() << "a refusal went unnoticed";
    } catch (const SlurmCommandError& e) {
        EXPECT_TRUE(
            contains(e.what(),
                     "sbatch exited with code 1: sbatch: error: Batch job submission failed: "
                     "Invalid account"))
            << e.what();
    }
    fake.write("sbatch", "echo \"$@\" | grep -q -- '--parsable' && echo 77");
    EXPECT_EQ(commands.submit({"--parsable", "job.sbatch"}), 77);
}

TEST(SlurmCommands, AJobNeitherSqueueNorSacctKnowsIsNotListed) {
    FakeSlurm fake("peridyn-fake-slurm-forgotten");
    const auto config = fake.config();
    SlurmCommands commands(config);
    // What squeue and sacct (without slurmdbd) answer for a job slurmctld has forgotten.
    fake.write("squeue", "echo 'slurm_load_jobs error: Invalid job id specified' >&2; exit 1");
    fake.write("sacct", "echo 'Slurm accounting storage is disabled' >&2; exit 1");
    EXPECT_FALSE(commands.status(12));
    fake.write("sacct", "echo '12|COMPLETED|0:0|node3'; echo '12.batch|COMPLETED|0:0|node3'");
    auto s = commands.status(12);
    ASSERT_TRUE(s);
    EXPECT_EQ(s->state, SlurmState::completed);
    EXPECT_EQ(s->nodes, "node3");
}

TEST(SlurmCommands, ASqueueThatDoesNotAnswerInTimeIsAnError) {
    FakeSlurm fake("peridyn-fake-slurm-slow");
    const auto config = fake.config();
    SlurmCommands commands(config);
    fake.write("squeue", "exec sleep 5");
    const auto t0 = std::chrono::steady_clock::now();
    try {
        commands.status(3);
        ADD_FAILURE() << "a silent squeue went unnoticed";
    } catch (const SlurmCommandError& e) {
        EXPECT_TRUE(contains(e.what(), "squeue did not answer within 1 s")) << e.what();
    }
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(4))
        << "it waited for the sleep";
    fake.write("squeue",
               "echo 'slurm_load_jobs error: Unable to contact slurm controller' >&2; exit 1");
    try {
        commands.status(3);
        ADD_FAILURE() << "an unreachable controller went unnoticed";
    } catch (const SlurmCommandError& e) {
        EXPECT_TRUE(contains(e.what(), "Unable to contact slurm controller")) << e.what();
    }
}

TEST(SlurmConfigCheck, NamesSlurmCannotTakeAreRefusedNamingTheFlag) {
    SlurmConfig c;
    EXPECT_NO_THROW(check_slurm_config(c));
    c.partition = "compute;rm";
    try {
        check_slurm_config(c);
        ADD_FAILURE();
    } catch (const std::invalid_argument& e) {
        EXPECT_TRUE(contains(e.what(), "--slurm-partition 'compute;rm'")) << e.what();
    }
    c = SlurmConfig{};
    c.memory_max_mb = 100;
    EXPECT_THROW(check_slurm_config(c), std::invalid_argument);
}
