// Studies against a real peridynd: a sweep of the smoke case followed over SSE
// to its end, its table compared byte for byte with the study library's table
// from local runs of the same members; refused sweeps queue nothing; cancel;
// a reproduce study whose mixity member is queued once its parent is done, and the
// report's figures drawn as `peridyn reproduce` draws them;
// kill -9 mid-study and the study finishes after the restart.
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>

#include "live_server.hpp"
#include "peridyn/study/plots.hpp"
#include "peridyn/study/study.hpp"

using namespace peridyn::test;
using nlohmann::json;

namespace {

const std::vector<std::string> kArgs = {"--workers",           "2",  "--threads", "1",
                                        "--progress-interval", "0.1"};

std::string study_path(std::int64_t id) { return "/api/v1/studies/" + std::to_string(id); }

json smoke_sweep() {
    return {{"base_case", smoke_case()},
            {"sweep",
             {{{"path", "/material/E"}, {"values", {2.27e8, 3.0e8}}},
              {{"path", "/stages/0/drives/1/velocity"}, {"values", {0.5, 0.4}}}}}};
}

std::vector<peridyn::study::SweepAxis> axes_of(const json& sweep) {
    std::vector<peridyn::study::SweepAxis> axes;
    for (const auto& a : sweep["sweep"])
        axes.push_back({a["path"].get<std::string>(), a["values"].get<std::vector<json>>()});
    return axes;
}

// Polls the study until its state is one of states.
json wait_for_study(const Client& client, std::int64_t id, const std::set<std::string>& states,
                    double timeout_s = 120) {
    auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    json study;
    while (std::chrono::steady_clock::now() < deadline) {
        auto r = client.get(study_path(id));
        if (r.status == 200) {
            study = r.json();
            if (states.count(study["state"].get<std::string>())) return study;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    ADD_FAILURE() << "study " << id << " did not reach the expected state; last: " << study.dump();
    return study;
}

// Each member of a plan run here, on one thread as the server's workers run them.
std::map<std::string, peridyn::study::MemberResult> run_locally(const peridyn::study::Plan& plan) {
    std::map<std::string, peridyn::study::MemberResult> results;
    for (const auto& m : plan.members) {
        json document = m.after.empty() ? m.document
                                        : peridyn::study::complete_document(m, results.at(m.after));
        auto loaded = peridyn::load_case(document);
        EXPECT_TRUE(loaded.ok()) << m.key;
        if (!loaded.ok()) continue;
        peridyn::Simulation sim(*loaded.value, peridyn::RunOptions{1, 0.5});
        peridyn::RunObserver quiet;
        auto summary = sim.run(quiet);
        results[m.key] = peridyn::study::observe(m, summary, sim.curve(), sim.state(), 0);
    }
    return results;
}

std::int64_t count_items(const Client& client, const std::string& target) {
    return static_cast<std::int64_t>(client.get(target + "?limit=200").items().size());
}

class Studies : public LiveServer {
protected:
    static void SetUpTestSuite() { start_server(kArgs); }
};

}  // namespace

TEST_F(Studies, SweepOfTheSmokeCaseIsFollowedOverSseAndItsTableIsTheLibrarysOnLocalRuns) {
    const json request = smoke_sweep();
    auto r = alice().post("/api/v1/studies", request);
    ASSERT_EQ(r.status, 202) << r.body;
    const std::int64_t id = r.json()["id"];
    EXPECT_EQ(r.json()["members"], 4);
    EXPECT_EQ(r.header("location"), study_path(id));

    SseClient stream(server->port(), study_path(id) + "/events",
                     {{"Authorization", "Bearer " + alice_token}});
    ASSERT_EQ(stream.status(), 200);
    std::vector<SseEvent> events;
    while (auto e = stream.next(60)) {
        if (e->comment) continue;
        events.push_back(*e);
        if (e->event == "end") break;
    }
    ASSERT_FALSE(events.empty());
    EXPECT_EQ(events.front().event, "study");
    EXPECT_EQ(json::parse(events.front().data)["members"].size(), 4u);
    ASSERT_EQ(events.back().event, "end") << "the stream ends when the study has finished";
    std::set<std::int64_t> succeeded;
    bool progress = false;
    for (const auto& e : events) {
        if (e.event != "member") continue;
        auto d = json::parse(e.data);
        EXPECT_EQ(d["study"], id);
        if (d.value("state", "") == "succeeded") succeeded.insert(d["member"].get<std::int64_t>());
        progress |= d.contains("fraction");
    }
    EXPECT_EQ(succeeded, (std::set<std::int64_t>{0, 1, 2, 3}));
    EXPECT_TRUE(progress) << "members' progress is forwarded";

    auto study = alice().get(study_path(id)).json();
    EXPECT_EQ(study["state"], "succeeded");
    EXPECT_DOUBLE_EQ(study["progress"].get<double>(), 1.0);
    // Members are ordinary jobs of their owner.
    for (const auto& m : study["members"]) {
        auto job = alice().get("/api/v1/jobs/" + std::to_string(m["job_id"].get<std::int64_t>()));
        ASSERT_EQ(job.status, 200);
        EXPECT_EQ(job.json()["owner"], "alice");
        EXPECT_EQ(job.json()["state"], "succeeded");
    }
    // The member's values went into its case.
    auto member3 =
        alice()
            .get("/api/v1/jobs/" +
                 std::to_string(study["members"][3]["job_id"].get<std::int64_t>()) + "/case")
            .json();
    EXPECT_DOUBLE_EQ(member3["material"]["E"].get<double>(), 3.0e8);
    EXPECT_DOUBLE_EQ(member3["stages"][0]["drives"][1]["velocity"].get<double>(), 0.4);

    // The table, as the library computes it from the same members run here.
    std::vector<peridyn::study::SweepIssue> issues;
    const auto plan = peridyn::study::plan_sweep(smoke_case(), axes_of(request), {}, issues);
    ASSERT_TRUE(issues.empty());
    const auto local = peridyn::study::analyse(plan, run_locally(plan));
    const auto* expected = peridyn::study::find_table(*local, "sweep");
    ASSERT_NE(expected, nullptr);
    auto csv = alice().get(study_path(id) + "/tables/sweep?format=csv");
    ASSERT_EQ(csv.status, 200);
    EXPECT_EQ(csv.header("content-type"), "text/csv; charset=utf-8");
    EXPECT_EQ(csv.body, expected->csv());
    auto table = alice().get(study_path(id) + "/tables/sweep").json();
    EXPECT_EQ(table["rows"].size(), 4u);
    EXPECT_TRUE(table["pending"].empty());
    auto report = alice().get(study_path(id) + "/report");
    ASSERT_EQ(report.status, 200);
    EXPECT_NE(report.body.find("4 of 4 finished"), std::string::npos) << report.body;
    EXPECT_EQ(alice().get(study_path(id) + "/tables/table1").status, 404);

    auto list = alice().get("/api/v1/studies").items();
    ASSERT_FALSE(list.empty());
    EXPECT_EQ(list[0]["id"], id);
    EXPECT_EQ(list[0]["state"], "succeeded");
}

TEST_F(Studies, ARefusedSweepNamesTheMemberAndPathAndQueuesNothing) {
    const auto jobs_before = count_items(alice(), "/api/v1/jobs");
    const auto studies_before = count_items(alice(), "/api/v1/studies");

    json missing = smoke_sweep();
    missing["sweep"][1]["path"] = "/material/Young";
    auto r = alice().post("/api/v1/studies", missing);
    ASSERT_EQ(r.status, 422) << r.body;
    auto errors = r.json()["errors"];
    ASSERT_EQ(errors.size(), 1u) << r.body;
    EXPECT_EQ(errors[0]["path"], "/material/Young");
    EXPECT_EQ(errors[0]["member"], 0);

    json refused = smoke_sweep();
    refused["sweep"][0]["values"] = {2.27e8, -1.0};
    r = alice().post("/api/v1/studies", refused);
    ASSERT_EQ(r.status, 422) << r.body;
    std::set<std::int64_t> members;
    const json refused_errors = r.json()["errors"];  // by value: r.json() is a temporary
    for (const auto& e : refused_errors) {
        EXPECT_EQ(e["path"], "/material/E") << e.dump();
        members.insert(e["member"].get<std::int64_t>());
    }
    EXPECT_EQ(members, (std::set<std::int64_t>{2, 3})) << "E = -1 is members 2 and 3" << r.body;

    json large = smoke_sweep();
    large["sweep"][0]["values"] = json::array();
    for (int k = 0; k < 129; ++k) large["sweep"][0]["values"].push_back(2e8 + k * 1e5);
    r = alice().post("/api/v1/studies", large);  // 129 x 2 = 258 members
    ASSERT_EQ(r.status, 422) << r.body;
    EXPECT_EQ(r.json()["errors"][0]["path"], "/sweep");

    r = alice().post("/api/v1/studies",
                     {{"study", "reproduce"}, {"options", {{"variants", {"nope"}}}}});
    ASSERT_EQ(r.status, 422) << r.body;
    EXPECT_EQ(r.json()["errors"][0]["path"], "/options/variants/0");
    r = alice().post("/api/v1/studies",
                     {{"base_case", smoke_case()}, {"case_id", 1}, {"sweep", json::array()}});
    EXPECT_EQ(r.status, 422);
    EXPECT_EQ(anonymous().post("/api/v1/studies", smoke_sweep()).status, 401);

    EXPECT_EQ(count_items(alice(), "/api/v1/jobs"), jobs_before);
    EXPECT_EQ(count_items(alice(), "/api/v1/studies"), studies_before);
}

TEST_F(Studies, CancelStopsTheMembersNotYetFinishedAndOnlyTheOwnerMayCancel) {
    json request = smoke_sweep();
    request["sweep"][0]["values"] = {2.27e8, 2.5e8, 2.75e8, 3.0e8};  // 8 members on 2 workers
    auto r = alice().post("/api/v1/studies", request);
    ASSERT_EQ(r.status, 202) << r.body;
    const std::int64_t id = r.json()["id"];
    EXPECT_EQ(bob().post(study_path(id) + "/cancel", json::object()).status, 403);
    r = alice().post(study_path(id) + "/cancel", json::object());
    ASSERT_TRUE(r.status == 200 || r.status == 202) << r.body;
    auto study = wait_for_study(alice(), id, {"cancelled", "succeeded", "failed"});
    EXPECT_EQ(study["state"], "cancelled");
    int cancelled = 0;
    for (const auto& m : study["members"]) {
        const std::string state = m["state"];
        EXPECT_TRUE(state == "cancelled" || state == "succeeded") << m.dump();
        cancelled += state == "cancelled";
    }
    EXPECT_GE(cancelled, 6) << "at most the two running members could finish first";
    auto table = alice().get(study_path(id) + "/tables/sweep").json();
    EXPECT_EQ(table["rows"].size() + table["pending"].size(), 8u);
}

TEST_F(Studies, AReproduceStudyQueuesTheMixityRunOnceItsBendingRunIsDone) {
    // At 10x the cases' loading rate (rate_scale 30000 against 3000): what is checked is the
    // order of the members, the tables and the report against local runs of the same plan, none
    // of which depends on the rate; at the cases' rate scb-mode1 alone took 122 s.
    auto r = alice().post(
        "/api/v1/studies",
        {{"study", "reproduce"},
         {"options",
          {{"quick", true}, {"rate_scale", 30000}, {"only", {"scb-mode1", "tear-x-dy0"}}}}});
    ASSERT_EQ(r.status, 202) << r.body;
    const std::int64_t id = r.json()["id"];
    auto study = alice().get(study_path(id)).json();
    ASSERT_EQ(study["members"].size(), 3u);
    EXPECT_EQ(study["members"][1]["key"], "main/scb-mode1/mixity");
    EXPECT_EQ(study["members"][1]["state"], "waiting");
    EXPECT_TRUE(study["members"][1]["job_id"].is_null());
    auto pending = alice().get(study_path(id) + "/tables/table1").json();
    EXPECT_EQ(pending["pending"], (json{"main/tear-x-dy0"}));

    study = wait_for_study(alice(), id, {"succeeded", "failed", "cancelled"}, 170);
    ASSERT_EQ(study["state"], "succeeded") << study.dump() << server->log();
    EXPECT_TRUE(study["members"][1]["job_id"].is_number_integer());
    // Table 1 as the library computes it from local runs of the same plan.
    peridyn::study::ReproduceOptions o;
    o.cases_dir = std::string(PERIDYN_PROTO_DIR) + "/cases";
    o.quick = true;
    o.rate_scale = 30000;
    o.only = {"scb-mode1", "tear-x-dy0"};
    const auto plan = peridyn::study::plan_reproduce(o);
    auto local = peridyn::study::analyse(plan, run_locally(plan));
    auto csv = alice().get(study_path(id) + "/tables/table1?format=csv");
    ASSERT_EQ(csv.status, 200);
    EXPECT_EQ(csv.body, peridyn::study::find_table(*local, "table1")->csv());
    auto report = alice().get(study_path(id) + "/report");
    ASSERT_EQ(report.status, 200);
    EXPECT_EQ(report.body.find("pending"), std::string::npos) << report.body;
    EXPECT_NE(report.body.find("Mode mixity at the notch tip"), std::string::npos);
    auto verdicts = alice().get(study_path(id) + "/verdicts").json()["items"];
    bool straight = false;
    for (const auto& v : verdicts)
        straight |= v["conclusion"].get<std::string>().find("mode-I crack runs straight") !=
                        std::string::npos &&
                    v["variants"][0]["shown"].is_string();
    EXPECT_TRUE(straight) << verdicts.dump();

    // The report's figures, drawn by the same library call as `peridyn reproduce` draws them.
    EXPECT_NE(report.body.find("](figures/mode1-mixed.png)"), std::string::npos) << report.body;
    auto unknown = alice().get(study_path(id) + "/figures/tear-z.png");
    EXPECT_EQ(unknown.status, 404);
    EXPECT_NE(unknown.body.find("mode1-mixed.png"), std::string::npos) << unknown.body;
    auto figure = alice().get(study_path(id) + "/figures/mode1-mixed.png");
    if (std::system("command -v gnuplot >/dev/null 2>&1") != 0) {
        EXPECT_EQ(figure.status, 503) << figure.body;
        return;
    }
    ASSERT_EQ(figure.status, 200) << figure.body;
    EXPECT_EQ(figure.header("content-type"), "image/png");
    const auto dir = std::filesystem::temp_directory_path() /
                     ("peridyn-local-figures-" + std::to_string(::getpid()));
    const auto drawn =
        peridyn::study::write_figures(*local, dir, peridyn::study::FigureInputs::write);
    ASSERT_TRUE(drawn.drawn) << drawn.problem;
    std::ifstream png(dir / "mode1-mixed.png", std::ios::binary);
    EXPECT_EQ(figure.body, std::string(std::istreambuf_iterator<char>(png), {}));
    std::filesystem::remove_all(dir);
}

TEST(StudyRestart, AStudyKilledMidwayFinishesAfterTheRestart) {
    const ScratchStore store("peridynd-study-restart");
    const std::vector<std::string> args = {
        "--workers", "1", "--threads", "1", "--checkpoint-interval", "0.3"};
    json request = smoke_sweep();
    request["sweep"] = {{{"path", "/material/E"}, {"values", {2.27e8, 2.5e8, 3.0e8}}}};
    std::int64_t id = 0;
    {
        ServerProcess first(store.db, args);
        first.start();
        Client alice(first.port(), store.alice_token);
        auto r = alice.post("/api/v1/studies", request);
        ASSERT_EQ(r.status, 202) << r.body;
        id = r.json()["id"];
        // Killed once the first member has finished and before the last has.
        auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
        json study;
        while (std::chrono::steady_clock::now() < deadline) {
            study = alice.get(study_path(id)).json();
            if (study["counts"].value("succeeded", 0) >= 1) break;
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
        }
        ASSERT_GE(study["counts"].value("succeeded", 0), 1) << study.dump();
        ASSERT_NE(study["state"], "succeeded") << "finished before the kill";
        first.kill9();
    }
    ServerProcess second(store.db, args);
    second.start();
    Client alice(second.port(), store.alice_token);
    auto study = wait_for_study(alice, id, {"succeeded", "failed", "cancelled"});
    ASSERT_EQ(study["state"], "succeeded") << study.dump() << second.log();
    auto table = alice.get(study_path(id) + "/tables/sweep").json();
    EXPECT_EQ(table["rows"].size(), 3u);
    EXPECT_TRUE(table["pending"].empty());
    // The rows are those of uninterrupted runs of the same members.
    std::vector<peridyn::study::SweepIssue> issues;
    const auto plan = peridyn::study::plan_sweep(smoke_case(), axes_of(request), {}, issues);
    const auto local = peridyn::study::analyse(plan, run_locally(plan));
    EXPECT_EQ(alice.get(study_path(id) + "/tables/sweep?format=csv").body,
              peridyn::study::find_table(*local, "sweep")->csv());
}
