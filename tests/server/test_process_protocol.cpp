// The child's events file is an input boundary: a stand-in for peridyn that
// writes malformed, truncated or hostile lines (chosen by the case's name)
// fails its job with a reason naming the line and the field; the server
// carries on, and a child that ignores SIGTERM is killed after the grace.
#include <sys/stat.h>

#include <fstream>

#include "live_server.hpp"

using namespace peridyn::test;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

// argv: run CASE --out DIR --events FILE ...; behaviour by the case's name.
constexpr const char* kFakePeridyn = R"sh(#!/bin/sh
case_file="$2"; events=""
while [ $# -gt 0 ]; do [ "$1" = "--events" ] && events="$2"; shift; done
# The server writes the case with sorted keys: the document's own name comes first.
name=$(grep -o '"name": *"[^"]*"' "$case_file" | head -n 1 | sed 's/.*: *"\(.*\)"/\1/')
start='{"event":"start","protocol":1,"pid":1,"host":"fake","particles":10,"bonds":20,"resumed_from_step":null}'
summary='{"status":"succeeded","steps":1}'
case "$name" in
  not-json) printf '%s\n%s\n' "$start" '{"event":"progress",' >> "$events" ;;
  wrong-type) printf '%s\n%s\n' "$start" '{"event":"progress","step":"ten","stage_index":0,"stage":"s","stage_count":1,"fraction":0.1,"elapsed_s":1,"eta_s":1,"force_N":0,"displacement_m":0,"broken_bonds":0}' >> "$events" ;;
  truncated) printf '%s\n%s' "$start" '{"event":"curve","step":1,"time_s":0' >> "$events" ;;
  outside) printf '%s\n%s\n' "$start" '{"event":"snapshot","file":"../../../etc/passwd","step":1,"time_s":0,"stage_index":0,"particles":10}' >> "$events" ;;
  no-start) printf '%s\n' '{"event":"end","status":"succeeded","summary":{}}' >> "$events" ;;
  after-end) printf '%s\n%s\n%s\n' "$start" "{\"event\":\"end\",\"status\":\"succeeded\",\"summary\":$summary}" '{"event":"message","text":"late"}' >> "$events" ;;
  bad-status) printf '%s\n%s\n' "$start" '{"event":"end","status":"fine","summary":{}}' >> "$events" ;;
  silent-exit) exit 5 ;;
  stubborn) trap '' TERM; printf '%s\n' "$start" >> "$events"; while :; do sleep 0.1; done ;;
  good) printf '%s\n%s\n%s\n' "$start" '{"event":"curve","step":1,"time_s":0.5,"stage_index":0,"broken_bonds":0,"displacement_m":[1e-6],"force_N":[2.5]}' "{\"event\":\"end\",\"status\":\"succeeded\",\"summary\":$summary}" >> "$events" ;;
esac
exit 0
)sh";

class ProcessProtocol : public LiveServer {
protected:
    static void SetUpTestSuite() {
        fake_dir = make_temp_dir("peridyn-fake");
        const auto script = fake_dir / "peridyn";
        std::ofstream(script) << kFakePeridyn;
        chmod(script.c_str(), 0755);
        start_server({"--executor", "process", "--peridyn", script.string(), "--workers", "2",
                      "--kill-grace", "1"});
    }
    static void TearDownTestSuite() {
        LiveServer::TearDownTestSuite();
        fs::remove_all(fake_dir);
    }
    // The quick case under another name.
    static json run_named(const std::string& name) {
        auto document = test_case("quick");
        document["name"] = name;
        auto r = alice().post("/api/v1/jobs", {{"case", document}});
        EXPECT_EQ(r.status, 202) << r.body;
        return wait_for_state(alice(), r.json()["id"].get<std::int64_t>(),
                              {"succeeded", "failed", "cancelled"}, 30);
    }
    static void expect_failure(const std::string& name, const std::vector<std::string>& parts) {
        auto job = run_named(name);
        EXPECT_EQ(job["state"], "failed") << name << ": " << job.dump();
        const auto error = job["error"].is_string() ? job["error"].get<std::string>() : "";
        for (const auto& part : parts)
            EXPECT_NE(error.find(part), std::string::npos) << name << ": " << error;
        EXPECT_EQ(anonymous().get("/api/v1/health").status, 200)
            << "the server carries on after " << name;
    }
    static inline fs::path fake_dir;
};

}  // namespace

TEST_F(ProcessProtocol, AWellFormedRunIsStored) {
    auto job = run_named("good");
    EXPECT_EQ(job["state"], "succeeded") << job.dump();
    EXPECT_EQ(job["placement"]["node"], "fake");
    auto points = alice()
                      .get("/api/v1/jobs/" + std::to_string(job["id"].get<int>()) + "/curve")
                      .json()["points"];
    ASSERT_EQ(points.size(), 1u);
    EXPECT_EQ(points[0]["force_N"][0], 2.5);
}

TEST_F(ProcessProtocol, MalformedLinesFailTheJobNamingTheLineAndField) {
    expect_failure("not-json", {"events.jsonl line 2", "not JSON"});
    expect_failure("wrong-type", {"line 2", "'step'", "integer"});
    expect_failure("outside", {"line 2", "'file'", "inside the job folder"});
    expect_failure("no-start", {"line 1", "start line"});
    expect_failure("after-end", {"line 3", "after the end"});
    expect_failure("bad-status", {"line 2", "'status'"});
}

TEST_F(ProcessProtocol, ATruncatedLastLineFailsTheJob) {
    expect_failure("truncated", {"line 2", "truncated"});
}

TEST_F(ProcessProtocol, AChildThatExitsWithoutItsEndLineFailsTheJob) {
    expect_failure("silent-exit", {"exited with code 5"});
}

TEST_F(ProcessProtocol, AChildIgnoringSigtermIsKilledAfterTheGrace) {
    auto document = test_case("quick");
    document["name"] = "stubborn";
    auto r = alice().post("/api/v1/jobs", {{"case", document}});
    ASSERT_EQ(r.status, 202);
    auto id = r.json()["id"].get<std::int64_t>();
    auto running = wait_for_state(alice(), id, {"running"}, 30);
    // Let it write its start line.
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    auto started = std::chrono::steady_clock::now();
    EXPECT_EQ(alice().post("/api/v1/jobs/" + std::to_string(id) + "/cancel", json::object()).status,
              202);
    auto job = wait_for_state(alice(), id, {"cancelled", "failed", "succeeded"}, 30);
    auto took = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    EXPECT_EQ(job["state"], "cancelled") << job.dump();
    EXPECT_NE(job["error"].get<std::string>().find("killed"), std::string::npos) << job.dump();
    EXPECT_GE(took, 0.9) << "SIGKILL came only after the 1 s grace";
    pid_t pid =
        static_cast<pid_t>(std::stoll(running["placement"]["external_id"].is_string()
                                          ? running["placement"]["external_id"].get<std::string>()
                                          : job["placement"]["external_id"].get<std::string>()));
    EXPECT_NE(kill(pid, 0), 0) << "the child is gone";
}
