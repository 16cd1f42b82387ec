// Checkpoint and resume: a run continued from a checkpoint (through the binary
// file format) ends with the same curve as the uninterrupted run.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "bar_specimen.hpp"
#include "case_builder.hpp"
#include "peridyn/simulation.hpp"

namespace peridyn::test {
namespace {

json smoke() {
    std::ifstream in(std::string(PERIDYN_PROTO_DIR) + "/cases/smoke.json");
    json doc = json::parse(in);
    doc["outputs"]["snapshot_every"] = 0;
    return doc;
}

class Recorder : public RunObserver {
public:
    explicit Recorder(int keep) : keep_(keep) {}
    void on_checkpoint(const Checkpoint& cp) override {
        if (++seen_ == keep_) kept = cp;
    }
    Checkpoint kept;

private:
    int keep_, seen_ = 0;
};

TEST(Checkpoint, ResumedRunMatchesUninterruptedRunThroughFracture) {
    const Case c = load_valid(smoke());
    RunOptions options{1, 10.0};
    options.checkpoint_interval_s = 1e-9;  // every 16 steps

    Simulation full(c, options);
    Recorder recorder(40);  // step 640 of ~1600: loaded, before the crack runs
    ASSERT_EQ(full.run(recorder).status, RunSummary::Status::succeeded);
    ASSERT_GT(recorder.kept.step, 0);
    const auto& reference = full.curve();

    std::stringstream file;
    recorder.kept.write(file);
    const Checkpoint restored = Checkpoint::read(file);
    EXPECT_EQ(restored.step, recorder.kept.step);

    Simulation resumed(c, RunOptions{1, 10.0}, restored);
    RunObserver quiet;
    const auto summary = resumed.run(quiet);
    ASSERT_EQ(summary.status, RunSummary::Status::succeeded);
    const auto& curve = resumed.curve();
    ASSERT_EQ(curve.size(), reference.size());
    double worst = 0;
    for (std::size_t k = 0; k < curve.size(); ++k) {
        ASSERT_EQ(curve[k].step, reference[k].step);
        EXPECT_EQ(curve[k].broken_bonds, reference[k].broken_bonds) << "point " << k;
        const double f0 = reference[k].force_N[0], f1 = curve[k].force_N[0];
        worst = std::max(worst, std::fabs(f1 - f0) / std::max(std::fabs(f0), 1e-30));
    }
    EXPECT_LT(worst, 1e-9);
    EXPECT_GT(reference.back().broken_bonds, 1000) << "the run must reach fracture for the check to mean much";
}

// A stop asked for on the step (or increment) that ends the last stage lets the run end:
// stopping there instead wrote a checkpoint at the end step whose resume stepped once
// more (a Slurm job stopped by a server shutdown at that moment ended with 60,001 steps
// of 60,000). A stop asked for at any earlier report still stops the run.
class StopAt : public RunObserver {
public:
    explicit StopAt(bool at_end) : at_end_(at_end) {}
    void on_progress(const Progress& p) override {
        reports += 1;
        if (!at_end_ || p.fraction >= 1.0) stop_ = true;
    }
    bool cancel_requested() override { return stop_; }
    int reports = 0;

private:
    bool at_end_;
    bool stop_ = false;
};

void expect_stop_at_the_end_finishes(const json& solver, std::int64_t steps) {
    auto doc = bar_document(4);
    doc["stages"] = pull_stages(1e-3, {{"type", "steps"}, {"steps", steps}});
    doc["solver"] = solver;
    const Case cs = load_valid(doc);
    {
        Simulation sim(cs, RunOptions{1, 1e9});
        StopAt stop(true);
        const auto summary = sim.run(stop);
        EXPECT_EQ(summary.status, RunSummary::Status::succeeded) << solver.dump();
        if (solver["type"] == "explicit")
            EXPECT_EQ(summary.steps, steps);
        else  // a curve point per load increment
            EXPECT_EQ(std::int64_t(sim.curve().size()), steps) << solver.dump();
        EXPECT_GE(stop.reports, 1);
    }
    {
        Simulation sim(cs, RunOptions{1, 0.0});  // a report at every chance: the first stops
        StopAt stop(false);
        EXPECT_EQ(sim.run(stop).status, RunSummary::Status::cancelled) << solver.dump();
    }
}

TEST(Checkpoint, AStopOnTheStepThatEndsTheRunLetsTheRunEnd) {
    expect_stop_at_the_end_finishes({{"type", "explicit"}, {"safety_factor", 0.8}}, 400);
    expect_stop_at_the_end_finishes(
        {{"type", "adr"}, {"increment", 2e-6}, {"tolerance", 1e-4}, {"max_iterations", 50000}}, 3);
    expect_stop_at_the_end_finishes(
        {{"type", "implicit"}, {"increment", 2e-6}, {"tolerance", 1e-8}}, 3);
}

TEST(Checkpoint, RefusesACheckpointOfAnotherBody) {
    const Case c = load_valid(smoke());
    Checkpoint cp;
    cp.particles = 7;
    cp.bonds = 9;
    EXPECT_THROW(Simulation(c, RunOptions{1, 10.0}, cp), std::invalid_argument);
    std::stringstream garbage("not a checkpoint at all");
    EXPECT_THROW(Checkpoint::read(garbage), std::runtime_error);
}

TEST(Checkpoint, RefusesAnOlderFormatVersionByName) {
    // A version-2 file (one float weight per slot lane) starts with this magic word.
    std::stringstream old(std::string("PDYNCKP2") + std::string(64, '\0'));
    try {
        Checkpoint::read(old);
        ADD_FAILURE() << "a version-2 checkpoint was read";
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find("format version 2"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("only version 3"), std::string::npos) << e.what();
    }
    // The current version round-trips its per-slot intact bits.
    Checkpoint cp;
    cp.bond_intact = {0xff, 0x0f, 0x00};
    std::stringstream file;
    cp.write(file);
    EXPECT_EQ(Checkpoint::read(file).bond_intact, cp.bond_intact);
}

}  // namespace
}  // namespace peridyn::test
