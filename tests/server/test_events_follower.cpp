// The events file follower on its own, against a real store: lines arriving
// in pieces, a stored run's numbering, resumes, and lines that must be
// refused; and the store's placement columns (migration 6).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "jobs/job_folder.hpp"
#include "jobs/job_reporter.hpp"
#include "metrics.hpp"
#include "server_process.hpp"
#include "store/store.hpp"

using namespace peridyn::server;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

class Follower : public ::testing::Test {
protected:
    void SetUp() override {
        dir = peridyn::test::make_temp_dir("peridyn-follower");
        store = std::make_unique<Store>((dir / "s.db").string(), 2);
        store->add_token("alice", false, "hash");
        NewJob j;
        j.owner_id = store->user_by_name("alice")->id;
        j.case_name = "c";
        j.document = "{}";
        j.particles = 10;
        j.ranks = 2;
        store->submit_job(j, 10);
        std::vector<StoredEvent> events;
        job = *store->claim_next_job(events, 1, "process");
        running = std::make_unique<RunningJob>(job.id);
        reporter = std::make_unique<JobReporter>(job.id, *store, hub, metrics, *running, 0.0);
        folder = dir / "jobs" / "1";
        fs::create_directories(folder);
        follower = std::make_unique<EventsFollower>(folder, job, *reporter, *store, hub);
    }
    void TearDown() override {
        follower.reset();
        reporter.reset();
        store.reset();
        fs::remove_all(dir);
    }
    void append(const std::string& text) {
        std::ofstream out(folder / kEventsFile, std::ios::app | std::ios::binary);
        out << text;
    }
    static std::string start_line(const std::string& resumed = "null") {
        return R"({"event":"start","protocol":1,"pid":7,"host":"node-a","particles":10,"bonds":20,"resumed_from_step":)" +
               resumed + "}\n";
    }
    static std::string curve_line(int step) {
        return R"({"event":"curve","step":)" + std::to_string(step) +
               R"(,"time_s":0.5,"stage_index":0,"broken_bonds":0,"displacement_m":[1e-6],"force_N":[2.5]})" +
               "\n";
    }
    std::string error_of(const std::string& text) {
        append(text);
        try {
            follower->finish();
        } catch (const ProtocolError& e) {
            return e.what();
        }
        return {};
    }

    fs::path dir, folder;
    std::unique_ptr<Store> store;
    EventHub hub;
    Metrics metrics;
    JobRecord job;
    std::unique_ptr<RunningJob> running;
    std::unique_ptr<JobReporter> reporter;
    std::unique_ptr<EventsFollower> follower;
};

}  // namespace

TEST_F(Follower, ALineWrittenInPiecesIsReadOnceWhole) {
    append(start_line());
    const auto line = curve_line(10);
    append(line.substr(0, 30));
    follower->poll();  // half a line while the child runs: wait for the rest
    EXPECT_TRUE(follower->started());
    EXPECT_TRUE(store->curve(job.id).empty());
    append(line.substr(30));
    append(curve_line(20));
    append(R"({"event":"end","status":"succeeded","summary":{"status":"succeeded","ranks":2}})"
           "\n");
    follower->finish();
    auto curve = store->curve(job.id);
    ASSERT_EQ(curve.size(), 2u);
    EXPECT_EQ(curve[0].index, 0);
    EXPECT_EQ(curve[1].point.step, 20);
    EXPECT_EQ(curve[1].point.force_N, std::vector<double>{2.5});
    ASSERT_TRUE(follower->end());
    EXPECT_EQ(follower->end()->status, "succeeded");
    EXPECT_EQ(follower->end()->summary["ranks"], 2);
    EXPECT_EQ(follower->host(), "node-a");
}

TEST_F(Follower, RefusesWhatTheProtocolDoesNotSay) {
    EXPECT_NE(error_of(curve_line(1)).find("line 1: the first line must be the start line"),
              std::string::npos);
}

TEST_F(Follower, ATruncatedLastLineIsAnError) {
    append(start_line());
    auto error = error_of(R"({"event":"curve","step":1)");
    EXPECT_NE(error.find("line 2: truncated"), std::string::npos) << error;
}

TEST_F(Follower, FieldsOfTheWrongKindAreNamed) {
    append(start_line());
    auto error =
        error_of(R"({"event":"curve","step":1,"time_s":"soon","stage_index":0,"broken_bonds":0,)"
                 R"("displacement_m":[1],"force_N":[1]})"
                 "\n");
    EXPECT_NE(error.find("line 2: field 'time_s' must be a number"), std::string::npos) << error;
}

TEST_F(Follower, AStartResumingFromACheckpointTheServerNeverSawIsRefused) {
    auto error = error_of(start_line("100"));
    EXPECT_NE(error.find("resumed from step 100 but the server holds no checkpoint"),
              std::string::npos)
        << error;
}

TEST_F(Follower, AnUnknownProtocolVersionIsRefused) {
    auto error = error_of(R"({"event":"start","protocol":2,"particles":1,"bonds":1})"
                          "\n");
    EXPECT_NE(error.find("field 'protocol'"), std::string::npos) << error;
}

TEST_F(Follower, PlacementIsStoredAndAnnounced) {
    auto events = store->set_placement(job.id, Store::Placement{"4242", "RUNNING", "node-b"});
    ASSERT_EQ(events.size(), 2u);  // the job's stream and the list
    EXPECT_EQ(events[0].kind, "placement");
    auto data = json::parse(events[0].data);
    EXPECT_EQ(data["external_id"], "4242");
    EXPECT_EQ(data["executor"], "process");
    EXPECT_EQ(data["ranks"], 2);
    // The same again changes nothing and says nothing.
    EXPECT_TRUE(
        store->set_placement(job.id, Store::Placement{"4242", std::nullopt, std::nullopt}).empty());
    auto stored = store->get_job(job.id);
    EXPECT_EQ(stored->executor, "process");
    EXPECT_EQ(stored->external_id, "4242");
    EXPECT_EQ(stored->external_state, "RUNNING");
    EXPECT_EQ(stored->node, "node-b");
    EXPECT_EQ(stored->ranks, 2);
    EXPECT_FALSE(stored->queue_position);
    auto counts = store->job_counts_by_executor("thread");
    EXPECT_EQ((counts[{"process", "running"}]), 1);
}
