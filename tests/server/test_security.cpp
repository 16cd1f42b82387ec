// The server's security properties (server/SECURITY.md), each against the code
// that enforces it: tokens on every route but health and metrics, owner checks
// on deletion, bound parameters in SQL, no token in the logs, and bodies of any
// shape answered with a 4xx while the server stays up.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>

#include "live_server.hpp"
#include "openapi_routes.hpp"
#include "http/router.hpp"
#include "server.hpp"

using namespace peridyn::test;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

// Every method + path of proto/openapi.yaml, the method upper-case.
std::vector<DescribedRoute> described_routes() {
    auto out = openapi_routes();
    for (auto& r : out)
        std::transform(r.method.begin(), r.method.end(), r.method.begin(), [](unsigned char c) { return std::toupper(c); });
    return out;
}

// A concrete target for a path pattern: {id} and {index} filled with `id`.
std::string concrete(std::string path, std::int64_t id) {
    for (const char* p : {"{id}", "{index}"}) {
        for (auto at = path.find(p); at != std::string::npos; at = path.find(p))
            path.replace(at, std::string(p).size(), std::to_string(id));
    }
    return path;
}

// The routes open without a token: health to anyone, metrics to loopback peers.
const std::set<std::string> kOpenRoutes = {"GET /api/v1/health", "GET /metrics"};

class Security : public LiveServer {
protected:
    static void SetUpTestSuite() {
        start_server({"--workers", "1", "--threads", "1", "--log-requests", "--max-queued-per-user", "100"});
    }
};

}  // namespace

// The router's own table: no mutating route is reachable without a token.
TEST(SecurityRoutes, NoMutatingRouteIsOpen) {
    using namespace peridyn::server;
    auto dir = make_temp_dir("peridyn-security");
    std::size_t mutating = 0;
    {
        ServerConfig config;
        config.db_path = (dir / "s.db").string();
        Server server(config);
        for (const auto& r : server.router().routes()) {
            if (r.method == http::verb::get || r.method == http::verb::head) continue;
            ++mutating;
            EXPECT_EQ(r.access, Access::user) << http::to_string(r.method) << " " << r.pattern;
        }
    }
    fs::remove_all(dir);
    EXPECT_GE(mutating, 5u);
}

TEST(SecurityRoutes, LoggedTargetsCarryNoAccessToken) {
    using peridyn::server::loggable_target;
    EXPECT_EQ(loggable_target("/api/v1/jobs"), "/api/v1/jobs");
    EXPECT_EQ(loggable_target("/api/v1/events?access_token=s3cret"), "/api/v1/events?access_token=REDACTED");
    EXPECT_EQ(loggable_target("/api/v1/jobs/1/events?a=1&access_token=s3cret&b=2"),
              "/api/v1/jobs/1/events?a=1&access_token=REDACTED&b=2");
    // Encoded forms of the name, a repeated parameter, one without '=' and a broken escape.
    EXPECT_EQ(loggable_target("/x?%61ccess_token=s3cret"), "/x?%61ccess_token=REDACTED");
    EXPECT_EQ(loggable_target("/x?access_token=a&access_token=b"), "/x?access_token=REDACTED&access_token=REDACTED");
    EXPECT_EQ(loggable_target("/x?access_token"), "/x?access_token=REDACTED");
    EXPECT_EQ(loggable_target("/x?%zz=s3cret"), "/x?%zz=REDACTED");
    EXPECT_EQ(loggable_target("/x?limit=5&cursor=9"), "/x?limit=5&cursor=9");
    // Stream tickets too: spent or expired by the time a log is read, but no log needs them.
    EXPECT_EQ(loggable_target("/api/v1/events?last_event_id=3&ticket=0a1b"),
              "/api/v1/events?last_event_id=3&ticket=REDACTED");
}

// Every route of proto/openapi.yaml but health and metrics answers 401 without a token,
// with a malformed one and with an unknown one, and a refused request changes nothing.
TEST_F(Security, EveryRouteButHealthAndMetricsWantsAToken) {
    auto created = alice().post("/api/v1/cases", test_case("quick"));
    ASSERT_EQ(created.status, 201) << created.body;
    const auto case_id = created.json()["id"].get<std::int64_t>();
    const auto cases_before = alice().get("/api/v1/cases?limit=200").items().size();

    auto routes = described_routes();
    ASSERT_GT(routes.size(), 15u);
    std::size_t mutating = 0;
    for (const auto& r : routes) {
        if (kOpenRoutes.count(r.method + " " + r.path)) continue;
        mutating += r.method != "GET";
        const auto target = concrete(r.path, case_id);
        const std::string body = r.method == "POST" ? test_case("quick").dump() : "";
        SCOPED_TRACE(r.method + " " + target);
        for (const auto& headers : std::vector<std::map<std::string, std::string>>{
                 {},
                 {{"Authorization", "Basic YWxpY2U6YWxpY2U="}},
                 {{"Authorization", "Bearer 0123456789abcdef0123456789abcdef"}}}) {
            auto h = headers;
            if (!body.empty()) h["Content-Type"] = "application/json";
            auto res = anonymous().request(r.method, target, body, h);
            EXPECT_EQ(res.status, 401) << res.body;
            EXPECT_EQ(res.header("www-authenticate").rfind("Bearer", 0), 0u);
        }
    }
    EXPECT_GE(mutating, 5u);
    EXPECT_EQ(alice().get("/api/v1/cases?limit=200").items().size(), cases_before);
    EXPECT_EQ(alice().get("/api/v1/cases/" + std::to_string(case_id)).status, 200);
}

TEST_F(Security, OnlyTheOwnerOrAnAdminDeletesACase) {
    auto created = alice().post("/api/v1/cases", test_case("quick"));
    ASSERT_EQ(created.status, 201) << created.body;
    const auto target = "/api/v1/cases/" + std::to_string(created.json()["id"].get<std::int64_t>());
    EXPECT_EQ(bob().get(target).status, 200);  // everyone may look
    EXPECT_EQ(bob().del(target).status, 403);
    EXPECT_EQ(alice().get(target).status, 200);
    EXPECT_EQ(root().del(target).status, 204);
    EXPECT_EQ(alice().get(target).status, 404);
}

// User-controlled text reaches SQL only as bound parameters: an injection attempt in the
// owner filter is a name like any other.
TEST_F(Security, QueryTextIsNeverSql) {
    ASSERT_EQ(alice().post("/api/v1/cases", test_case("quick")).status, 201);
    ASSERT_FALSE(alice().get("/api/v1/cases?owner=alice").items().empty());
    for (const char* owner : {"alice%27%20OR%20%271%27%3D%271", "x%27%3B%20DROP%20TABLE%20cases%3B%20--",
                              "alice%22%20OR%201%3D1%20--"}) {
        auto r = alice().get(std::string("/api/v1/cases?owner=") + owner);
        ASSERT_EQ(r.status, 200) << owner << ": " << r.body;
        EXPECT_TRUE(r.items().empty()) << owner << ": " << r.body;
    }
    EXPECT_FALSE(alice().get("/api/v1/cases?owner=alice").items().empty());
    EXPECT_EQ(alice().get("/api/v1/jobs?owner=alice%27%20OR%201%3D1%20--").status / 100, 2);
}

// With --log-requests, every request is a log line; no token or stream ticket appears in
// any of them, whether it came in the Authorization header, as ?access_token= (refused,
// valid or not) or as a ?ticket=.
TEST_F(Security, LogsContainNoToken) {
    const std::string stray = "f00dfeedf00dfeedf00dfeedf00dfeedf00dfeedf00dfeedf00dfeedf00dfeed";
    EXPECT_EQ(alice().get("/api/v1/me").status, 200);
    EXPECT_EQ(alice().get("/api/v1/jobs?limit=1").status, 200);
    EXPECT_EQ(alice().post("/api/v1/cases", test_case("quick")).status, 201);
    EXPECT_EQ(anonymous().get("/api/v1/jobs?access_token=" + alice_token).status, 401);
    EXPECT_EQ(anonymous().get("/api/v1/jobs/1/events?access_token=" + stray).status, 401);
    EXPECT_EQ(anonymous().get("/api/v1/me?limit=1&%61ccess_token=" + alice_token).status, 401);
    {
        SseClient refused(server->port(), "/api/v1/events?access_token=" + bob_token);
        EXPECT_EQ(refused.status(), 401);
    }
    const std::string ticket =
        bob().post("/api/v1/stream-tickets", json::object()).json()["ticket"];
    {
        SseClient events(server->port(), "/api/v1/events?ticket=" + ticket);
        EXPECT_EQ(events.status(), 200);
    }
    EXPECT_EQ(as(root_token).get("/api/v1/nowhere?access_token=" + root_token).status, 404);
    // The lines above were written before their answers were sent.
    const auto log = server->log();
    EXPECT_NE(log.find("GET /api/v1/me 200"), std::string::npos) << log;
    EXPECT_NE(log.find("access_token=REDACTED"), std::string::npos) << log;
    EXPECT_NE(log.find("ticket=REDACTED"), std::string::npos) << log;
    for (const auto& token : {alice_token, bob_token, root_token, stray, ticket}) {
        EXPECT_EQ(log.find(token), std::string::npos) << "a token is in the log:\n" << log;
        EXPECT_EQ(log.find(token.substr(0, 16)), std::string::npos) << "part of a token is in the log:\n" << log;
    }
}

// A body nested a million levels deep is a 4xx naming the document, on every route that
// takes a body, and the server stays up. (It used to overflow the stack hashing the body.)
TEST_F(Security, DeeplyNestedBodiesAreRefusedAndTheServerStaysUp) {
    const std::string deep = std::string(1'000'000, '[') + std::string(1'000'000, ']');
    const std::vector<std::pair<std::string, std::string>> posts = {
        {"/api/v1/cases", deep},
        {"/api/v1/cases", "{\"case\": " + deep + "}"},
        {"/api/v1/jobs", "{\"case\": " + deep + "}"},
        {"/api/v1/jobs", "{\"case_id\": " + deep + "}"},
        {"/api/v1/jobs", "{\"case_id\": 1, \"x\": " + deep + "}"},
        {"/api/v1/jobs", deep},
    };
    for (const auto& [target, body] : posts) {
        SCOPED_TRACE(target + " " + body.substr(0, 16));
        auto r = alice().request("POST", target, body, {{"Content-Type", "application/json"}});
        EXPECT_GE(r.status, 400) << r.body.substr(0, 300);
        EXPECT_LT(r.status, 500) << r.body.substr(0, 300);
        EXPECT_EQ(r.header("content-type"), "application/problem+json");
        ASSERT_EQ(anonymous().get("/api/v1/health").status, 200) << "the server went down";
    }
}

// A 10 MB case name is over the body limit (413); a 1 MB one is a 422 at /name.
TEST_F(Security, HugeStringsAreRefusedWithTheirLimit) {
    auto big = test_case("quick");
    big["name"] = std::string(10'000'000, 'a');
    auto r = alice().request("POST", "/api/v1/cases", big.dump(), {{"Content-Type", "application/json"}});
    EXPECT_EQ(r.status, 413) << r.body.substr(0, 300);
    auto fits = test_case("quick");
    fits["name"] = std::string(1'000'000, 'a');
    r = alice().post("/api/v1/cases", fits);
    ASSERT_EQ(r.status, 422) << r.body.substr(0, 300);
    EXPECT_NE(r.body.find("\"/name\""), std::string::npos) << r.body.substr(0, 300);
    EXPECT_NE(r.body.find("at most 100 characters"), std::string::npos) << r.body.substr(0, 300);
    EXPECT_LT(r.body.size(), 10'000u) << "the error echoes the string";
    EXPECT_EQ(anonymous().get("/api/v1/health").status, 200);
}
