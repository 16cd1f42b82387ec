// The analysis over a partial set of results: finished rows from a real run,
// pending rows for the rest, and results kept as JSON read back unchanged.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "peridyn/study/study.hpp"
#include "study_cases.hpp"

namespace {

using nlohmann::json;
using namespace peridyn;
using namespace peridyn::study;

const std::string& cases = peridyn::test::study_cases_dir;
json smoke() { return peridyn::test::smoke_document(); }

struct Ran {
    MemberResult result;
    ParticleState state;
};

Ran run(const Member& m) {
    Simulation sim(*m.loaded, RunOptions{1, 0.5});
    RunObserver quiet;
    RunSummary s = sim.run(quiet);
    Ran r;
    r.state = sim.state();
    r.result = observe(m, s, sim.curve(), r.state, 1.0);
    return r;
}

TEST(StudyAnalysis, ReproduceWithNoResultsShowsEveryRowPending) {
    ReproduceOptions o;
    o.cases_dir = cases;
    o.quick = true;
    o.only = {"scb-mode1", "tear-x-dy0", "tear-x-dy2", "tear-z-confined"};
    o.rate_study = {30000};
    const Plan plan = plan_reproduce(o);
    const auto a = analyse(plan, {});
    const Table* t1 = find_table(*a, "table1");
    ASSERT_NE(t1, nullptr);
    EXPECT_TRUE(t1->rows.empty());
    EXPECT_EQ(t1->pending, (std::vector<std::string>{"main/tear-x-dy0", "main/tear-x-dy2"}));
    EXPECT_NE(t1->markdown.find("| 0 | pending |"), std::string::npos) << t1->markdown;
    EXPECT_NE(t1->markdown.find("| 2 | pending |"), std::string::npos);
    EXPECT_EQ(t1->csv(),
              "delta_y_mm,delta_x_stage1_mm,delta_x_at_max_mm,max_fx_N,study_delta_x_stage1_mm,"
              "study_delta_x_at_max_mm,study_max_fx_N,rel_diff,qs_delta_x_at_max_mm,qs_max_fx_N,"
              "qs_rel_diff\n");
    const Table* rate = find_table(*a, "rate-study");
    ASSERT_NE(rate, nullptr);
    EXPECT_EQ(rate->pending.size(), 4u) << "two cases at the main rate and at 30000";
    const Table* tz = find_table(*a, "tear-z");
    ASSERT_NE(tz, nullptr);
    EXPECT_EQ(tz->pending, (std::vector<std::string>{"main/tear-z-confined"}));
    // Nothing has run: no verdict is shown, and the report still renders.
    for (const auto& v : verdicts(*a))
        for (const auto& c : v.per_variant) EXPECT_TRUE(c.shown.empty()) << v.conclusion;
    const std::string md = report(*a, {});
    EXPECT_NE(md.find("(pending) particles"), std::string::npos);
    EXPECT_NE(md.find("| main | scb-mode1 | pending |"), std::string::npos);
}

TEST(StudyAnalysis, SweepTableFillsInFromFinishedMembers) {
    std::vector<SweepIssue> issues;
    const Plan plan =
        plan_sweep(smoke(), {{"/material/E", {json(2.27e8), json(3.0e8)}}}, {}, issues);
    ASSERT_TRUE(issues.empty());
    const Ran first = run(plan.members[0]);
    ASSERT_EQ(first.result.summary.status, RunSummary::Status::succeeded);
    const auto a = analyse(plan, {{"sweep/0", first.result}});
    const Table* t = find_table(*a, "sweep");
    ASSERT_NE(t, nullptr);
    EXPECT_EQ(t->columns, (std::vector<std::string>{"member", "/material/E", "pull_max_force_N",
                                                    "pull_displacement_at_max_m", "broken_bonds",
                                                    "steps", "status"}));
    ASSERT_EQ(t->rows.size(), 1u);
    EXPECT_EQ(t->pending, (std::vector<std::string>{"sweep/1"}));
    // The row's peak is the curve's largest |force|, computed here independently.
    double peak = 0;
    for (const auto& p : first.result.curve) peak = std::max(peak, std::fabs(p.force_N[0]));
    ASSERT_GT(peak, 0);
    EXPECT_NEAR(std::stod(t->rows[0][2]), peak, 1e-9 * peak);
    EXPECT_EQ(std::stoll(t->rows[0][4]), first.result.summary.broken_bonds);
    EXPECT_EQ(t->rows[0][6], "succeeded");
    const json j = t->to_json();
    EXPECT_DOUBLE_EQ(j["rows"][0][1].get<double>(), 2.27e8);
    EXPECT_EQ(j["pending"], (json{"sweep/1"}));
    EXPECT_NE(report(*a, {}).find("1 of 2 finished"), std::string::npos);
}

TEST(StudyResults, ObservablesAndSummaryReadBackAsTheAnalysisUsesThem) {
    std::vector<SweepIssue> issues;
    const Plan plan = plan_sweep(smoke(), {{"/material/E", {json(2.27e8)}}}, {}, issues);
    Ran ran = run(plan.members[0]);
    MemberResult r = ran.result;
    // The smoke case's pre-crack runs along x = 0 up to y = 10 mm.
    r.crack = trace_crack(ran.state, 0.010, 0.001, 0.25, 0.006);
    r.has_crack = true;
    r.mixity = notch_tip_mixity(ran.state, 0.010, 0.001, 0.003);
    r.has_mixity = true;
    MemberResult back;
    observables_from_json(json::parse(observables_to_json(r).dump()), back);
    ASSERT_TRUE(back.has_crack && back.has_mixity);
    ASSERT_EQ(back.crack.points.size(), r.crack.points.size());
    EXPECT_EQ(back.crack.angle_at_start_deg, r.crack.angle_at_start_deg);
    EXPECT_EQ(back.crack.top_y_m, r.crack.top_y_m);
    EXPECT_EQ(back.mixity.opening_m, r.mixity.opening_m);
    EXPECT_EQ(back.mixity.pairs, r.mixity.pairs);
    const RunSummary s = summary_from_json(json::parse(r.summary.to_json().dump()));
    EXPECT_EQ(s.status, r.summary.status);
    EXPECT_EQ(s.steps, r.summary.steps);
    EXPECT_EQ(s.broken_bonds, r.summary.broken_bonds);
    EXPECT_EQ(s.dt, r.summary.dt);
    EXPECT_EQ(s.thickness_treatment, r.summary.thickness_treatment);
    EXPECT_EQ(s.separated_stages, r.summary.separated_stages);
}

}  // namespace
