// Under load: while two jobs run and a burst of ~100 concurrent clients reads
// the job list, jobs and curves, the health endpoint keeps answering promptly.
#include <atomic>
#include <mutex>

#include "live_server.hpp"

using namespace peridyn::test;
using nlohmann::json;

TEST(Load, HealthKeepsAnsweringWhileAHundredClientsReadAndTwoJobsRun) {
    constexpr int kClients = 100;
    constexpr double kBurstSeconds = 8;
    constexpr double kHealthBudgetSeconds = 2;
    const ScratchStore store("peridynd-load");
    const auto& db = store.db;
    const auto& token = store.alice_token;
    ServerProcess server(db, {"--workers", "2", "--threads", "1", "--progress-interval", "0.25"});
    server.start();
    Client alice(server.port(), token);

    auto document = test_case("long");
    document["stages"][0]["end"]["steps"] = 5'000'000;  // outlasts the burst; cancelled after it
    document["outputs"]["curve_every"] = 500;
    std::vector<std::int64_t> ids;
    for (int i = 0; i < 2; ++i) {
        auto r = alice.post("/api/v1/jobs", {{"case", document}});
        ASSERT_EQ(r.status, 202) << r.body;
        ids.push_back(r.json()["id"]);
    }
    for (auto id : ids) wait_for_state(alice, id, {"running"});

    const std::vector<std::string> targets = {"/api/v1/jobs",
                                              "/api/v1/jobs/" + std::to_string(ids[0]),
                                              "/api/v1/jobs/" + std::to_string(ids[1]) + "/curve",
                                              "/api/v1/jobs/" + std::to_string(ids[1]),
                                              "/api/v1/jobs/" + std::to_string(ids[0]) + "/curve"};
    std::atomic<bool> stop{false};
    std::atomic<std::int64_t> answered{0}, failed{0};
    std::mutex failures_mutex;
    std::map<int, int> failures;  // status -> count
    std::vector<std::thread> clients;
    for (int c = 0; c < kClients; ++c) {
        clients.emplace_back([&, c] {
            Client reader(server.port(), token);
            for (std::size_t k = static_cast<std::size_t>(c); !stop; ++k) {
                HttpResult r;
                try {
                    r = reader.get(targets[k % targets.size()]);
                } catch (const std::exception&) {
                    r.status = -1;
                }
                if (r.status == 200) {
                    ++answered;
                } else {
                    ++failed;
                    std::lock_guard lock(failures_mutex);
                    ++failures[r.status];
                }
            }
        });
    }

    // Health, polled throughout the burst, each answer timed.
    Client anonymous(server.port());
    std::vector<double> health_s;
    int health_bad = 0;
    auto burst_end =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(kBurstSeconds);
    while (std::chrono::steady_clock::now() < burst_end) {
        auto t0 = std::chrono::steady_clock::now();
        HttpResult r;
        try {
            r = anonymous.get("/api/v1/health");
        } catch (const std::exception&) {
            r.status = -1;
        }
        health_s.push_back(
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        if (r.status != 200 || r.json()["status"] != "ok") ++health_bad;
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    stop = true;
    for (auto& t : clients) t.join();

    ASSERT_GE(health_s.size(), 10u);
    EXPECT_EQ(health_bad, 0);
    double worst = *std::max_element(health_s.begin(), health_s.end());
    EXPECT_LT(worst, kHealthBudgetSeconds) << "slowest of " << health_s.size() << " health checks";
    EXPECT_GT(answered.load(), kClients) << "the readers were answered too";
    std::string failure_text;
    for (auto [status, n] : failures)
        failure_text += std::to_string(status) + ": " + std::to_string(n) + "; ";
    EXPECT_EQ(failed.load(), 0) << failure_text;
    std::cerr << "load: " << answered << " reads answered, " << failed << " failed; health worst "
              << worst << " s over " << health_s.size() << " checks\n";

    for (auto id : ids) alice.request("POST", "/api/v1/jobs/" + std::to_string(id) + "/cancel");
    for (auto id : ids) wait_for_state(alice, id, {"cancelled"});
    EXPECT_EQ(server.terminate(), 0) << server.log();
}
