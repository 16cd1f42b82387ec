// Solver work runs at a lower CPU priority than the server's own threads
// (--solver-nice, default 10), so that requests are answered while jobs use
// every core: the thread executor's solver threads and the process
// executor's children, read from /proc while a job runs.
#include <fstream>
#include <sstream>

#include "live_server.hpp"

using namespace peridyn::test;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

// Field 19 of /proc/.../stat: the nice value (after the command in parentheses).
int nice_of(const fs::path& stat) {
    std::ifstream in(stat);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    auto close = text.rfind(')');
    if (close == std::string::npos) return -100;
    std::istringstream fields(text.substr(close + 2));
    std::string field;
    for (int k = 3; k <= 19 && fields >> field; ++k) {
        if (k == 19) return std::stoi(field);
    }
    return -100;
}

json long_case() {
    auto document = test_case("long");
    document["stages"][0]["end"]["steps"] = 3000000;
    return document;
}

}  // namespace

TEST(SolverPriority, TheThreadExecutorsSolverThreadsAreNicedAndTheServersAreNot) {
    ScratchStore scratch("peridynd-nice-thread");
    ServerProcess server(scratch.db, {"--threads", "2", "--solver-nice", "7"});
    server.start();
    Client client(server.port(), scratch.alice_token);
    auto r = client.post("/api/v1/jobs", {{"case", long_case()}});
    ASSERT_EQ(r.status, 202) << r.body;
    auto id = r.json()["id"].get<std::int64_t>();
    wait_for_state(client, id, {"running"});
    std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the OpenMP team is up
    int niced = 0, normal = 0;
    for (const auto& task :
         fs::directory_iterator("/proc/" + std::to_string(server.pid()) + "/task")) {
        int n = nice_of(task.path() / "stat");
        if (n == 7) ++niced;
        if (n == 0) ++normal;
    }
    EXPECT_GE(niced, 2) << "the worker thread and its OpenMP thread";
    EXPECT_GE(normal, 3) << "the main, I/O and handler threads keep their priority";
    client.post("/api/v1/jobs/" + std::to_string(id) + "/cancel", json::object());
    wait_for_state(client, id, {"cancelled"});
    EXPECT_EQ(server.terminate(), 0) << server.log();
}

TEST(SolverPriority, TheProcessExecutorsChildrenAreNiced) {
    ScratchStore scratch("peridynd-nice-process");
    ServerProcess server(scratch.db,
                         {"--executor", "process", "--peridyn", PERIDYN_CLI, "--threads", "1",
                          "--solver-nice", "10"});
    server.start();
    Client client(server.port(), scratch.alice_token);
    auto r = client.post("/api/v1/jobs", {{"case", long_case()}});
    ASSERT_EQ(r.status, 202) << r.body;
    auto id = r.json()["id"].get<std::int64_t>();
    json job = wait_for_state(client, id, {"running"});
    for (int k = 0; k < 200 && !job["placement"]["external_id"].is_string(); ++k) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
        job = client.get("/api/v1/jobs/" + std::to_string(id)).json();
    }
    ASSERT_TRUE(job["placement"]["external_id"].is_string()) << job.dump();
    const auto child = job["placement"]["external_id"].get<std::string>();
    EXPECT_EQ(nice_of("/proc/" + child + "/stat"), 10);
    EXPECT_EQ(nice_of("/proc/" + std::to_string(server.pid()) + "/stat"), 0);
    client.post("/api/v1/jobs/" + std::to_string(id) + "/cancel", json::object());
    wait_for_state(client, id, {"cancelled"});
    EXPECT_EQ(server.terminate(), 0) << server.log();
}
