// A server shared by the tests of one suite: a temporary store with users
// alice and bob and the admin root, started once per suite.
#pragma once

#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "http_client.hpp"
#include "server_process.hpp"

namespace peridyn::test {

inline nlohmann::json read_json(const std::filesystem::path& path) {
    std::ifstream in(path);
    if (!in) throw std::runtime_error("cannot read " + path.string());
    return nlohmann::json::parse(in);
}

inline nlohmann::json test_case(const std::string& name) {
    return read_json(std::filesystem::path(PERIDYN_SERVER_TEST_DATA) / (name + ".json"));
}

inline nlohmann::json smoke_case() {
    return read_json(std::filesystem::path(PERIDYN_PROTO_DIR) / "cases" / "smoke.json");
}

// Polls GET /api/v1/jobs/{id} until its state is one of states.
inline nlohmann::json wait_for_state(const Client& client, std::int64_t id, const std::set<std::string>& states,
                                     double timeout_s = 60) {
    auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    nlohmann::json job;
    while (std::chrono::steady_clock::now() < deadline) {
        auto r = client.get("/api/v1/jobs/" + std::to_string(id));
        if (r.status == 200) {
            job = r.json();
            if (states.count(job["state"].get<std::string>())) return job;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    ADD_FAILURE() << "job " << id << " did not reach the expected state in " << timeout_s << " s; last: " << job.dump();
    return job;
}

class LiveServer : public ::testing::Test {
protected:
    static void start_server(std::vector<std::string> args) {
        dir = make_temp_dir("peridynd-test");
        db = dir / "store.db";
        alice_token = add_token(db, "alice");
        bob_token = add_token(db, "bob");
        root_token = add_token(db, "root", true);
        server = std::make_unique<ServerProcess>(db, std::move(args));
        server->start();
    }
    static void TearDownTestSuite() {
        if (server) {
            EXPECT_EQ(server->terminate(), 0) << server->log();
            server.reset();
        }
        std::filesystem::remove_all(dir);
    }
    static Client as(const std::string& token) { return Client(server->port(), token); }
    static Client alice() { return as(alice_token); }
    static Client bob() { return as(bob_token); }
    static Client root() { return as(root_token); }
    static Client anonymous() { return Client(server->port()); }

    static inline std::filesystem::path dir, db;
    static inline std::string alice_token, bob_token, root_token;
    static inline std::unique_ptr<ServerProcess> server;
};

}  // namespace peridyn::test
