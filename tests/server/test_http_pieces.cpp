// HTTP pieces on their own: routing, percent-decoding, static files and
// traversal, and proto/openapi.yaml against the routes the server registers.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <set>

#include "api/api_common.hpp"
#include "openapi_routes.hpp"
#include "http/router.hpp"
#include "server.hpp"
#include "server_process.hpp"
#include "http/static_files.hpp"

using namespace peridyn::server;
namespace fs = std::filesystem;

TEST(Router, MatchesParametersAndReportsAllowedMethods) {
    Router router;
    auto ok = [](RequestContext&) -> Reply { return Response{}; };
    router.add(http::verb::get, "/api/v1/jobs/{id}", Access::user, ok);
    router.add(http::verb::post, "/api/v1/jobs/{id}/cancel", Access::user, ok);
    auto m = router.match(http::verb::get, "/api/v1/jobs/42");
    ASSERT_TRUE(m.route);
    EXPECT_EQ(m.params.at("id"), "42");
    auto wrong = router.match(http::verb::get, "/api/v1/jobs/42/cancel");
    EXPECT_FALSE(wrong.route);
    ASSERT_EQ(wrong.allowed.size(), 1u);
    EXPECT_EQ(wrong.allowed[0], http::verb::post);
    EXPECT_FALSE(router.match(http::verb::get, "/api/v1/jobs/").route);
    EXPECT_FALSE(router.match(http::verb::get, "/api/v1/jobs/42/x").route);
}

TEST(Router, PercentDecodingRefusesBrokenEscapesAndNul) {
    EXPECT_EQ(percent_decode("a%20b", false).value(), "a b");
    EXPECT_EQ(percent_decode("a+b", true).value(), "a b");
    EXPECT_FALSE(percent_decode("%4", false));
    EXPECT_FALSE(percent_decode("%zz", false));
    EXPECT_FALSE(percent_decode("a%00b", false));
    auto q = parse_query("state=running&owner=al%69ce&flag");
    ASSERT_TRUE(q);
    EXPECT_EQ(q->at("owner"), "alice");
    EXPECT_EQ(q->at("flag"), "");
}

class StaticFilesTest : public ::testing::Test {
protected:
    void SetUp() override {
        root = peridyn::test::make_temp_dir("peridyn-web");
        outside = root.parent_path() / (root.filename().string() + "-secret.txt");
        fs::create_directories(root / "web" / "js");
        std::ofstream(root / "web" / "index.html") << "<h1>peridyn</h1>";
        std::ofstream(root / "web" / "js" / "app.js") << "console.log(1)";
        std::ofstream(root / "secret.txt") << "do not serve";
        std::ofstream(outside) << "do not serve";
    }
    void TearDown() override {
        fs::remove_all(root);
        fs::remove(outside);
    }
    fs::path root, outside;
};

TEST_F(StaticFilesTest, ServesFilesWithTheirTypesAndIndexForFolders) {
    StaticFiles files((root / "web").string());
    auto index = files.serve("/");
    EXPECT_EQ(index.result(), http::status::ok);
    EXPECT_EQ(index.body(), "<h1>peridyn</h1>");
    EXPECT_EQ(index[http::field::content_type], "text/html; charset=utf-8");
    auto js = files.serve("/js/app.js");
    EXPECT_EQ(js.result(), http::status::ok);
    EXPECT_EQ(js[http::field::content_type], "text/javascript; charset=utf-8");
    EXPECT_EQ(files.serve("/missing.css").result(), http::status::not_found);
}

TEST_F(StaticFilesTest, RefusesEveryFormOfClimbingOut) {
    StaticFiles files((root / "web").string());
    for (const std::string& path : std::vector<std::string>{"/../secret.txt", "/js/../../secret.txt", "/%2e%2e/secret.txt", "/%2E%2E/secret.txt",
                             "/..%2fsecret.txt", "/..%5csecret.txt", "/.%2e/secret.txt", "/..\\secret.txt",
                             "/%252e%252e/secret.txt", "/../" + outside.filename().string(), "/%00"}) {
        auto res = files.serve(path);
        EXPECT_NE(res.result(), http::status::ok) << path;
        EXPECT_EQ(res.body().find("do not serve"), std::string::npos) << path;
    }
}

// Every route the server registers is in proto/openapi.yaml and vice versa.
TEST(OpenApi, DescribesExactlyTheRoutesTheServerServes) {
    auto dir = peridyn::test::make_temp_dir("peridyn-openapi");
    ServerConfig config;
    config.db_path = (dir / "s.db").string();
    std::set<std::string> served;
    {
        Server server(config);
        for (const auto& r : server.router().routes()) {
            std::string method(http::to_string(r.method));
            std::transform(method.begin(), method.end(), method.begin(), [](unsigned char c) { return std::tolower(c); });
            served.insert(method + " " + r.pattern);
        }
    }
    fs::remove_all(dir);

    ASSERT_TRUE(fs::exists(fs::path(PERIDYN_PROTO_DIR) / "openapi.yaml")) << "proto/openapi.yaml is missing";
    std::set<std::string> described;
    for (const auto& r : peridyn::test::openapi_routes()) described.insert(r.method + " " + r.path);
    for (const auto& r : served) EXPECT_TRUE(described.count(r)) << r << " is served but not in openapi.yaml";
    for (const auto& r : described) EXPECT_TRUE(served.count(r)) << r << " is in openapi.yaml but not served";
    EXPECT_GT(served.size(), 15u);
}

// The job JSON the server sends and openapi.yaml's Job schema name the same
// fields, where it runs (Placement) included.
TEST(OpenApi, DescribesEveryFieldOfAJobAndItsPlacement) {
    JobRecord job;
    job.id = 1;
    job.state = "queued";
    job.queue_position = 1;
    auto sent = job_json(job);
    auto check = [](const std::string& schema, const nlohmann::json& object) {
        auto properties = peridyn::test::openapi_schema_properties(schema);
        ASSERT_FALSE(properties.empty()) << "no " << schema << " schema in openapi.yaml";
        std::set<std::string> described(properties.begin(), properties.end());
        for (const auto& [key, value] : object.items())
            EXPECT_TRUE(described.count(key)) << schema << "." << key << " is sent but not in openapi.yaml";
        for (const auto& key : described) {
            if (schema == "Placement" && key == "id") continue;  // in placement events only
            EXPECT_TRUE(object.contains(key)) << schema << "." << key << " is in openapi.yaml but not sent";
        }
    };
    check("Job", sent);
    check("Placement", sent["placement"]);
    EXPECT_EQ(sent["queue_position"], 1);
    EXPECT_EQ(sent["placement"]["ranks"], 1);
}
