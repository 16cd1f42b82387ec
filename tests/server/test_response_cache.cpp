// Reads served from the response cache: never older than the store, an ETag
// that changes with every change and gives 304 while nothing changed, entries
// per job that another job's progress leaves valid, bounded curve and job-list
// pages, and bad query strings refused without a change.
#include <sqlite3.h>

#include "http/response_cache.hpp"
#include "live_server.hpp"
#include "store/store.hpp"

using namespace peridyn::test;
using nlohmann::json;

namespace {

class ResponseCache : public LiveServer {
protected:
    static void SetUpTestSuite() {
        start_server({"--workers", "1", "--threads", "1", "--progress-interval", "0.05"});
    }

    static std::int64_t submit(const json& document) {
        auto r = alice().post("/api/v1/jobs", {{"case", document}});
        EXPECT_EQ(r.status, 202) << r.body;
        return r.json().value("id", std::int64_t{0});
    }

    // One number straight from the store's file (SQL with one ? for the job id).
    static std::int64_t store_count(const std::string& sql, std::int64_t job_id) {
        sqlite3* h = nullptr;
        sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr);
        sqlite3_busy_timeout(h, 5000);
        sqlite3_stmt* st = nullptr;
        sqlite3_prepare_v2(h, sql.c_str(), -1, &st, nullptr);
        sqlite3_bind_int64(st, 1, job_id);
        std::int64_t value = -1;
        if (st && sqlite3_step(st) == SQLITE_ROW) value = sqlite3_column_int64(st, 0);
        sqlite3_finalize(st);
        sqlite3_close(h);
        return value;
    }

    // The list's tag once the store has stopped changing (a finished job's
    // worker may still write just after its final state).
    static std::string settled_tag() {
        std::string tag = alice().get("/api/v1/jobs").header("etag");
        for (int k = 0; k < 100; ++k) {
            std::this_thread::sleep_for(std::chrono::milliseconds(100));
            auto next = alice().get("/api/v1/jobs").header("etag");
            if (next == tag) break;
            tag = next;
        }
        return tag;
    }

    static HttpResult get_if_none_match(const std::string& target, const std::string& tag) {
        return alice().request("GET", target, {}, {{"If-None-Match", tag}});
    }
};

json long_case() {
    auto document = test_case("long");
    document["stages"][0]["end"]["steps"] = 3'000'000;
    return document;
}

std::string job_path(std::int64_t id) { return "/api/v1/jobs/" + std::to_string(id); }

void expect_bad_parameter(const HttpResult& r, const std::string& parameter) {
    EXPECT_EQ(r.status, 400) << r.body;
    auto body = json::parse(r.body, nullptr, false);
    ASSERT_TRUE(body.is_object()) << r.body;
    bool named = false;
    for (const auto& e : body["errors"]) named = named || e.value("path", "") == parameter;
    EXPECT_TRUE(named) << "no error naming " << parameter << " in " << r.body;
}

}  // namespace

// While a job runs its curve, detail and the list change many times a second;
// each read must show at least what the store held when the read was sent.
TEST_F(ResponseCache, EveryReadShowsWhatTheStoreHeldBeforeIt) {
    auto id = submit(long_case());
    wait_for_state(alice(), id, {"running"});
    for (int k = 0; k < 40; ++k) {
        const auto points = store_count("SELECT count(*) FROM curve_points WHERE job_id = ?", id);
        const auto seq = store_count("SELECT last_seq FROM jobs WHERE id = ?", id);
        auto curve = alice().get(job_path(id) + "/curve");
        ASSERT_EQ(curve.status, 200) << curve.body;
        EXPECT_GE(static_cast<std::int64_t>(curve.json()["points"].size()), points) << "read " << k;
        auto job = alice().get(job_path(id));
        ASSERT_EQ(job.status, 200);
        EXPECT_GE(job.json()["last_event_id"].get<std::int64_t>(), seq) << "read " << k;
        auto list = alice().get("/api/v1/jobs?state=running");
        ASSERT_EQ(list.status, 200);
        ASSERT_EQ(list.items().size(), 1u) << list.body;
        EXPECT_EQ(list.items()[0]["id"], id);
        EXPECT_GE(list.items()[0]["last_event_id"].get<std::int64_t>(), seq) << "read " << k;
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    // The same reads, twice, so that they are cached; then a change through the API.
    for (int k = 0; k < 2; ++k) {
        alice().get(job_path(id));
        alice().get(job_path(id) + "/curve");
        alice().get("/api/v1/jobs?state=running");
    }
    ASSERT_EQ(alice().post(job_path(id) + "/cancel", json::object()).status, 202);
    wait_for_state(alice(), id, {"cancelled"});
    EXPECT_EQ(alice().get(job_path(id)).json()["state"], "cancelled");
    EXPECT_EQ(alice().get(job_path(id) + "/curve").json()["state"], "cancelled");
    for (const auto& j : alice().get("/api/v1/jobs?state=running").items()) EXPECT_NE(j["id"], id);
}

TEST_F(ResponseCache, AnEtagGives304UntilTheStoreChanges) {
    auto id = submit(test_case("quick"));
    wait_for_state(alice(), id, {"succeeded", "failed", "cancelled"});
    settled_tag();
    for (const std::string& target :
         {job_path(id), job_path(id) + "/curve", std::string("/api/v1/jobs")}) {
        auto first = alice().get(target);
        ASSERT_EQ(first.status, 200) << target;
        const auto tag = first.header("etag");
        ASSERT_FALSE(tag.empty()) << target;
        EXPECT_EQ(tag.front(), '"') << tag;
        EXPECT_NE(first.header("cache-control").find("no-cache"), std::string::npos);
        EXPECT_EQ(alice().get(target).header("etag"), tag) << "nothing changed: " << target;

        auto same = get_if_none_match(target, tag);
        EXPECT_EQ(same.status, 304) << target;
        EXPECT_TRUE(same.body.empty());
        EXPECT_EQ(same.header("etag"), tag);
        EXPECT_EQ(get_if_none_match(target, "\"other\", W/" + tag).status, 304)
            << "a list, weak form";
        EXPECT_EQ(get_if_none_match(target, "\"other\"").status, 200);
    }
    // Another representation of the same curve has its own tag.
    auto json_tag = alice().get(job_path(id) + "/curve").header("etag");
    auto csv = alice().get(job_path(id) + "/curve?format=csv");
    ASSERT_EQ(csv.status, 200);
    EXPECT_NE(csv.header("etag"), json_tag);
    EXPECT_EQ(get_if_none_match(job_path(id) + "/curve?format=csv", json_tag).status, 200);

    // A change anywhere in the store: the old tag no longer matches, and the body is new.
    const auto before = alice().get(job_path(id));
    auto other = submit(test_case("quick"));
    auto after = get_if_none_match("/api/v1/jobs", before.header("etag"));
    EXPECT_EQ(after.status, 200);
    EXPECT_EQ(after.items()[0]["id"], other);
    wait_for_state(alice(), other, {"succeeded", "failed", "cancelled"});
}

// A finished job's reads keep their tag, and stay cached, while another job writes its
// progress many times a second; the running job's own tag moves with it.
TEST_F(ResponseCache, ARunningJobLeavesAFinishedJobsTagsValid) {
    auto done = submit(test_case("quick"));
    wait_for_state(alice(), done, {"succeeded", "failed", "cancelled"});
    auto running = submit(long_case());
    wait_for_state(alice(), running, {"running"});
    // Tags taken once the running job has started (its submission and start change the
    // store as a whole): from here on it writes only its own progress.
    const auto job_tag = alice().get(job_path(done)).header("etag");
    const auto curve_tag = alice().get(job_path(done) + "/curve").header("etag");
    const auto running_tag = alice().get(job_path(running)).header("etag");
    // Progress written and seen: the running job's last event id moves on, twice.
    std::int64_t seen = alice().get(job_path(running)).json()["last_event_id"];
    int moves = 0;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (moves < 2 && std::chrono::steady_clock::now() < deadline) {
        std::int64_t now = alice().get(job_path(running)).json()["last_event_id"];
        if (now > seen) ++moves, seen = now;
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ASSERT_EQ(moves, 2) << "the running job wrote no progress";
    EXPECT_EQ(get_if_none_match(job_path(done), job_tag).status, 304);
    EXPECT_EQ(get_if_none_match(job_path(done) + "/curve", curve_tag).status, 304);
    EXPECT_EQ(get_if_none_match(job_path(running), running_tag).status, 200);
    ASSERT_EQ(alice().post(job_path(running) + "/cancel", json::object()).status, 202);
    wait_for_state(alice(), running, {"cancelled"});
}

TEST_F(ResponseCache, CurvePagesAreBoundedAndCoverTheCurveOnce) {
    auto id = submit(test_case("quick"));
    wait_for_state(alice(), id, {"succeeded", "failed", "cancelled"});
    auto whole = alice().get(job_path(id) + "/curve").json();
    const auto points = whole["points"];
    ASSERT_GE(points.size(), 10u);
    EXPECT_TRUE(whole["next_after"].is_null()) << "a short curve fits in the default page";

    json paged = json::array();
    std::int64_t after = -1;
    for (int page = 0; page < 1000; ++page) {
        auto r = alice().get(job_path(id) + "/curve?limit=3&after=" + std::to_string(after)).json();
        ASSERT_LE(r["points"].size(), 3u);
        for (const auto& p : r["points"]) paged.push_back(p);
        if (r["next_after"].is_null()) break;
        after = r["next_after"].get<std::int64_t>();
    }
    EXPECT_EQ(paged, points);
    EXPECT_EQ(alice().get(job_path(id) + "/curve?limit=100000").json()["points"], points);
}

TEST_F(ResponseCache, BadQueryStringsAreRefusedNamingTheParameterAndChangeNothing) {
    auto id = submit(test_case("quick"));
    wait_for_state(alice(), id, {"succeeded", "failed", "cancelled"});
    // The list's tag names the store's version: the same tag after the bad requests means
    // that none of them changed anything.
    const auto tag = settled_tag();
    const auto curve = job_path(id) + "/curve";
    expect_bad_parameter(alice().get(curve + "?limit=0"), "limit");
    expect_bad_parameter(alice().get(curve + "?limit=100001"), "limit");
    expect_bad_parameter(alice().get(curve + "?limit=ten"), "limit");
    expect_bad_parameter(alice().get(curve + "?limit=5&after=-2"), "after");
    expect_bad_parameter(alice().get(curve + "?after=1.5"), "after");
    expect_bad_parameter(alice().get(curve + "?format=xml"), "format");
    expect_bad_parameter(alice().get("/api/v1/jobs?limit=0"), "limit");
    expect_bad_parameter(alice().get("/api/v1/jobs?limit=201"), "limit");
    expect_bad_parameter(alice().get("/api/v1/jobs?cursor=abc"), "cursor");
    expect_bad_parameter(alice().get("/api/v1/jobs?state=finished"), "state");
    // A bad query with a matching tag is still refused, not answered 304.
    expect_bad_parameter(get_if_none_match("/api/v1/jobs?limit=0", tag), "limit");
    EXPECT_EQ(get_if_none_match("/api/v1/jobs", tag).status, 304);
}

namespace {

// A store with two jobs of alice's and a cache in front of it, as the handlers use it.
struct TwoJobs {
    std::filesystem::path dir = make_temp_dir("peridyn-cache-per-job");
    peridyn::server::Store store{(dir / "s.db").string(), 2};
    peridyn::server::ResponseCache cache;
    std::int64_t a = 0, b = 0;
    std::map<std::string, int> builds;  // by key

    TwoJobs() {
        store.add_token("alice", false, std::string(64, 'a'));
        peridyn::server::NewJob job;
        job.owner_id = store.user_by_name("alice")->id;
        job.case_name = "quick";
        job.document = test_case("quick").dump();
        job.request_sha256 = "x";
        a = store.submit_job(job, 0).job.id;
        b = store.submit_job(job, 0).job.id;
    }
    ~TwoJobs() { std::filesystem::remove_all(dir); }

    // GET of key, showing job `job_id` alone (or the whole store): its entity tag.
    std::string read(const std::string& key, std::optional<std::int64_t> job_id) {
        peridyn::server::Request request{peridyn::server::http::verb::get, "/" + key, 11};
        peridyn::server::RequestContext ctx{request, "/" + key, {}, {}, std::nullopt, {}, false};
        auto res =
            cache.serve(store, ctx, key, job_id, [&]() -> peridyn::server::ResponseCache::Body {
                ++builds[key];
                return {"application/json", "{}"};
            });
        return std::string(res[peridyn::server::http::field::etag]);
    }
    void progress(std::int64_t job) { store.record_progress(job, R"({"step":1})", {}, 0); }
};

}  // namespace

TEST(ResponseCachePerJob, AnotherJobsProgressLeavesAJobsEntryAndItsTag) {
    TwoJobs s;
    const auto tag = s.read("job/a", s.a);
    s.read("curve/a", s.a);
    EXPECT_EQ(s.read("job/a", s.a), tag);
    // Job b runs: progress, a curve point, a snapshot's message, a checkpoint.
    s.progress(s.b);
    s.store.append_message(s.b, "running on");
    s.store.save_checkpoint(s.b, 10, {});
    EXPECT_EQ(s.read("job/a", s.a), tag) << "job a did not change";
    s.read("curve/a", s.a);
    EXPECT_EQ(s.builds["job/a"], 1);
    EXPECT_EQ(s.builds["curve/a"], 1);
    EXPECT_EQ(s.cache.size(), 2u);
}

TEST(ResponseCachePerJob, AChangeToAJobOrToEverythingInvalidatesItsEntry) {
    TwoJobs s;
    const auto first = s.read("job/a", s.a);
    s.read("job/b", s.b);
    s.progress(s.a);
    const auto second = s.read("job/a", s.a);
    EXPECT_NE(second, first);
    EXPECT_EQ(s.builds["job/a"], 2) << "a's own progress";
    s.read("job/b", s.b);
    EXPECT_EQ(s.builds["job/b"], 1) << "a's progress is not b's";
    // A change the store does not confine to one job (a cancellation) invalidates every job's.
    s.store.request_cancel(s.b);
    EXPECT_NE(s.read("job/a", s.a), second);
    s.read("job/b", s.b);
    EXPECT_EQ(s.builds["job/a"], 3);
    EXPECT_EQ(s.builds["job/b"], 2);
}

TEST(ResponseCachePerJob, TheJobListChangesWithAnyJob) {
    TwoJobs s;
    const auto tag = s.read("jobs", std::nullopt);
    s.progress(s.b);
    EXPECT_NE(s.read("jobs", std::nullopt), tag);
    EXPECT_EQ(s.builds["jobs"], 2);
}
