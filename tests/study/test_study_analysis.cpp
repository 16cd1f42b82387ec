// The analysis over a partial set of results: finished rows from a real run,
// pending rows for the rest, and results kept as JSON read back unchanged.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <fstream>
#include <map>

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

// A bending member's result with a straight crack path from the notch tip
// (y = 40 mm) at `angle_deg` up to `top_mm`, or no path (top_mm = 0).
MemberResult bent(const Member& m, double peak_N, double angle_deg, double top_mm) {
    MemberResult r;
    r.summary.status = RunSummary::Status::succeeded;
    const std::size_t n = m.loaded->outputs.observables.size();
    for (int k = 0; k <= 2; ++k) {
        CurvePoint p;
        p.displacement_m.assign(n, -0.001 * k);
        p.force_N.assign(n, -peak_N * (k == 1 ? 1.0 : 0.5 * k));
        r.curve.push_back(p);
    }
    r.has_crack = true;
    const double slope = std::tan(angle_deg * 3.141592653589793 / 180);
    for (double y = 40.5; y <= top_mm; y += 1.0)
        r.crack.points.push_back({slope * (y - 40) * 1e-3, y * 1e-3, 3});
    if (!r.crack.points.empty()) r.crack.top_y_m = r.crack.points.back().y_m;
    r.crack.angle_at_start_deg = r.crack.points.empty() ? 0.0 : angle_deg;
    return r;
}

std::map<std::string, MemberResult> sweep_results(
    const Plan& plan, const std::map<std::string, std::array<double, 2>>& paths) {
    std::map<std::string, MemberResult> results;
    for (const auto& [key, angle_top] : paths) {
        const Member* m = plan.find(key);
        EXPECT_NE(m, nullptr) << key;
        if (m) results[key] = bent(*m, 1000, angle_top[0], angle_top[1]);
    }
    return results;
}

// The reproduction of scb-mixed alone (its sweep and mixity members) at --quick.
Plan quick_mixed_plan() {
    ReproduceOptions o;
    o.cases_dir = cases;
    o.quick = true;
    o.only = {"scb-mixed"};
    return plan_reproduce(o);
}

// At the quick spacing (h = 2.5 mm) the angle is fitted over 15 mm above the tip.
TEST(StudyAnalysis, TheSweepsVerdictCountsOnlyCracksThatRunTheFitLength) {
    const Plan plan = quick_mixed_plan();
    // A 16-degree slope over a 4 mm path, and no path at all, beside long straight cracks.
    const auto a = analyse(plan, sweep_results(plan, {{"main/scb-mixed/x=-45", {5.5, 75}},
                                                      {"main/scb-mixed/x=-30", {6.7, 77}},
                                                      {"main/scb-mixed", {0.0, 79}},
                                                      {"main/scb-mixed/x=-7.5", {16.2, 44.5}},
                                                      {"main/scb-mixed/x=-3.75", {0.0, 0}}}));
    const Table* t = find_table(*a, "mixed-sweep");
    ASSERT_NE(t, nullptr);
    ASSERT_EQ(t->rows.size(), 5u);
    ASSERT_EQ(t->columns.size(), 8u);
    EXPECT_EQ(t->columns[6], "crack_length_mm");
    EXPECT_EQ(t->columns[7], "crack_fit_length_mm");
    ASSERT_EQ(t->rows[3].size(), 8u);
    ASSERT_EQ(t->rows[4].size(), 8u);
    EXPECT_NEAR(std::stod(t->rows[3][6]), 4.5, 1e-9) << "crack length of x = -7.5";
    EXPECT_NEAR(std::stod(t->rows[3][7]), 15.0, 1e-9);
    EXPECT_NEAR(std::stod(t->rows[4][6]), 0.0, 1e-12);
    EXPECT_NE(t->markdown.find("the largest crack angle is 6.7 degrees: no support position turns"),
              std::string::npos)
        << t->markdown;
    EXPECT_NE(t->markdown.find("-7.5 mm (the crack runs 4.5 mm) and -3.75 mm (no crack path)"),
              std::string::npos)
        << t->markdown;
    EXPECT_NE(t->markdown.find("| 16.2 (path shorter than the fit) | 44.5 |"), std::string::npos);
    EXPECT_NE(t->markdown.find("| no path | no path |"), std::string::npos);

    // A long crack at 12 degrees turns it.
    const auto b = analyse(plan, sweep_results(plan, {{"main/scb-mixed/x=-45", {5.5, 75}},
                                                      {"main/scb-mixed/x=-30", {12.0, 77}}}));
    const Table* u = find_table(*b, "mixed-sweep");
    ASSERT_NE(u, nullptr);
    EXPECT_NE(u->markdown.find("the largest crack angle is 12.0 degrees: the crack turns"),
              std::string::npos)
        << u->markdown;
    EXPECT_EQ(u->pending.size(), 3u);
}

// The study's mixed-mode verdict does not read a direction into a short path.
TEST(StudyAnalysis, AShortMixedModeCrackIsNotAnAngle) {
    const Plan plan = quick_mixed_plan();
    auto verdict_of = [&](double angle, double top_mm) {
        const auto a = analyse(plan, sweep_results(plan, {{"main/scb-mixed", {angle, top_mm}}}));
        for (const auto& v : verdicts(*a))
            if (v.conclusion.find("mixed-mode crack leaves the notch tip") != std::string::npos)
                return v.per_variant.at(0);
        ADD_FAILURE() << "no mixed-mode verdict";
        return Verdict::Cell{};
    };
    const auto short_path = verdict_of(16.2, 44.5);
    EXPECT_FALSE(short_path.holds);
    EXPECT_EQ(short_path.shown,
              "the crack runs 4.5 mm above the notch tip, short of the 15.0 mm its angle is "
              "fitted over");
    const auto long_path = verdict_of(16.2, 79);
    EXPECT_TRUE(long_path.holds);
    EXPECT_EQ(long_path.shown, "16.2 deg");
}

// A through-thickness tearing result: F_z rising to 80 N at Delta_z = 10 mm in the
// tearing stage, then falling; first bond broken at 5 mm; separated at 40 mm.
MemberResult torn(const Member& m) {
    MemberResult r;
    r.summary.status = RunSummary::Status::succeeded;
    const int stage = int(m.loaded->stages.size()) - 1;
    r.summary.separated_stages = {stage};
    const std::size_t n = m.loaded->outputs.observables.size();
    for (int k = 0; k <= 8; ++k) {
        CurvePoint p;
        p.stage_index = stage;
        p.broken_bonds = k >= 1 ? 10 * k : 0;
        p.displacement_m.assign(n, 0.005 * k);
        p.force_N.assign(n, k <= 2 ? 40.0 * k : 80.0 - 10 * (k - 2));
        r.curve.push_back(p);
    }
    return r;
}

// The report says how each variant treats the thickness from its own cases: the
// lps variant keeps the main runs' bonded layers, the literal one's are unbonded.
TEST(StudyAnalysis, TheThicknessReasonNamesEachVariantsOwnLayers) {
    ReproduceOptions o;
    o.cases_dir = cases;
    o.quick = true;
    o.only = {"tear-z-dy0"};
    o.variants = {"lps", "literal"};
    const Plan plan = plan_reproduce(o);
    std::map<std::string, MemberResult> results;
    for (const std::string key : {"main/tear-z-dy0", "lps/tear-z-dy0", "literal/tear-z-dy0"}) {
        const Member* m = plan.find(key);
        ASSERT_NE(m, nullptr) << key;
        results[key] = torn(*m);
    }
    const std::string md = report(*analyse(plan, results), {});
    EXPECT_NE(md.find("With the main runs' bonded layers the first bond"), std::string::npos) << md;
    EXPECT_NE(md.find("with the lps variant's bonded layers at"), std::string::npos) << md;
    EXPECT_NE(md.find("with the literal variant's unbonded layers at"), std::string::npos) << md;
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
