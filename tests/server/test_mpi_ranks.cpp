// A job on MPI ranks through the process executor: `mpirun -np 2 peridyn run`
// for a case with /parallel/ranks 2 under --max-ranks 2, its summary's
// `ranks` field read back from the API. Needs an MPI-enabled peridyn; when
// the built one is not (a 2-rank mpirun of it writes no `ranks` into
// summary.json), the test says so and skips.
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "live_server.hpp"
#include "executors/process_executor.hpp"

using namespace peridyn::test;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

const char* kMpirunArgs = "--allow-run-as-root --oversubscribe";

std::string which(const std::string& program) {
    const char* path = std::getenv("PATH");
    std::istringstream dirs(path ? path : "");
    for (std::string dir; std::getline(dirs, dir, ':');)
        if (!dir.empty() && access((fs::path(dir) / program).c_str(), X_OK) == 0)
            return fs::path(dir) / program;
    return {};
}

}  // namespace

TEST(MpiRanks, AJobAskingTwoRanksRunsUnderMpirunOnTwoRanks) {
    const auto mpirun = which("mpirun");
    if (mpirun.empty()) GTEST_SKIP() << "no mpirun on PATH (Debian: openmpi-bin)";
    ScratchStore scratch("peridynd-mpi");
    // Is the built peridyn MPI-enabled? Ask it, under the same mpirun.
    auto document = test_case("quick");
    std::ofstream(scratch.dir / "quick.json") << document.dump();
    const auto probe = scratch.dir / "probe";
    const std::string command = mpirun + " " + kMpirunArgs + " -np 2 " + PERIDYN_CLI + " run " +
                                (scratch.dir / "quick.json").string() + " --out " + probe.string() +
                                " --quiet --threads 1 > " + (scratch.dir / "probe.log").string() +
                                " 2>&1";
    ASSERT_EQ(std::system(command.c_str()), 0) << "mpirun -np 2 peridyn run failed: " << command;
    const auto probe_summary = read_json(probe / "summary.json");
    if (!probe_summary.contains("ranks"))
        GTEST_SKIP()
            << "the built peridyn is not MPI-enabled: under mpirun -np 2 its summary.json has no "
               "\"ranks\" field";
    ASSERT_EQ(probe_summary["ranks"], 2);

    ServerProcess server(scratch.db,
                         {"--executor", "process", "--peridyn", PERIDYN_CLI, "--max-ranks", "2",
                          "--mpirun", mpirun, "--mpirun-args", kMpirunArgs, "--threads", "1"});
    server.start();
    Client client(server.port(), scratch.alice_token);
    document["parallel"] = {{"ranks", 2}};
    auto r = client.post("/api/v1/jobs", {{"case", document}});
    ASSERT_EQ(r.status, 202) << r.body;
    auto id = r.json()["id"].get<std::int64_t>();
    auto job = wait_for_state(client, id, {"succeeded", "failed", "cancelled"}, 120);
    ASSERT_EQ(job["state"], "succeeded") << job.dump() << server.log();
    EXPECT_EQ(job["placement"]["ranks"], 2);
    EXPECT_EQ(job["summary"]["ranks"], 2) << job["summary"].dump();
    // Three ranks are more than this server runs.
    document["parallel"]["ranks"] = 3;
    auto refused = client.post("/api/v1/jobs", {{"case", document}});
    EXPECT_EQ(refused.status, 422) << refused.body;
    EXPECT_NE(refused.body.find("/parallel/ranks"), std::string::npos) << refused.body;
    EXPECT_EQ(server.terminate(), 0) << server.log();
}

// The command line of a job on ranks: waiting ranks yield the shared cores, and the admin's
// --mpirun-args come after, so they can restore spinning. One rank: no mpirun at all.
TEST(MpiRanks, AJobOnRanksYieldsWhileWaitingUnlessTheAdminsArgumentsSayOtherwise) {
    peridyn::server::ServerConfig config;
    config.mpirun_args = "--oversubscribe --mca mpi_yield_when_idle 0";
    peridyn::server::JobRecord job;
    job.id = 7;
    job.ranks = 2;
    const auto argv = peridyn::server::child_command(config, "/opt/peridyn", "/usr/bin/mpirun", job,
                                                     "/srv/jobs/7", false);
    const std::vector<std::string> head = {"/usr/bin/mpirun",
                                           "-np",
                                           "2",
                                           "--mca",
                                           "mpi_yield_when_idle",
                                           "1",
                                           "--oversubscribe",
                                           "--mca",
                                           "mpi_yield_when_idle",
                                           "0",
                                           "/opt/peridyn",
                                           "run"};
    ASSERT_GE(argv.size(), head.size());
    EXPECT_EQ(std::vector<std::string>(argv.begin(), argv.begin() + head.size()), head);
    job.ranks = 1;
    const auto one = peridyn::server::child_command(config, "/opt/peridyn", "/usr/bin/mpirun", job,
                                                    "/srv/jobs/7", false);
    ASSERT_FALSE(one.empty());
    EXPECT_EQ(one[0], "/opt/peridyn");
    EXPECT_EQ(std::find(one.begin(), one.end(), "--mca"), one.end());
}
