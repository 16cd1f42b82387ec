// The stage loop the three solvers share. Each stage: the drives and holds of
// the stage, then one solver step (an explicit time step, a relaxed load
// increment, a Newton-solved load increment) after another until the stage's
// end condition holds; after each step the checks every solver makes alike:
//   - the stage's max_steps cap (the run fails before its step max_steps + 1),
//   - the curve point: its forces and displacements finite (else the run fails),
//     then the force-drop and the separation ends, the point recorded,
//   - a damage snapshot every outputs.snapshot_every steps,
//   - progress, a stop asked for by the observer, a checkpoint on its interval,
//   - the stop after RunOptions::stop_after_stage.
// A solver supplies only what is its own through SolverStep.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "simulation_impl.hpp"

namespace peridyn::detail {

class StageLoop;

class SolverStep {
public:
    virtual ~SolverStep() = default;
    // What one step is called in messages ("steps", "increments").
    virtual const char* step_unit() const = 0;
    // A stage starts afresh (not resumed from a checkpoint): the solver's own start values.
    virtual void start_stage() {}
    // Every stage, fresh or resumed, once its prescribed set is in place (and, when fresh,
    // after start_stage). Returns why the stage cannot run, or nothing.
    virtual std::string begin_stage(const Stage&) { return {}; }
    // Steps of the current stage so far (what max_steps caps and a steps end counts).
    virtual std::int64_t stage_count() const = 0;
    // Steps of the whole run so far (what outputs.snapshot_every counts).
    virtual std::int64_t run_count() const = 0;
    // One step. False stops the run: the summary then says why (failed or cancelled).
    virtual bool advance(StageLoop& loop, int stage_index) = 0;
    // A curve point every this many steps of a stage (and at its end).
    virtual std::int64_t curve_every() const = 0;
    // True: progress after every step (and the checkpoint clock read every step);
    // false: the clocks are read every 16 steps and progress is timed.
    virtual bool reports_every_step() const = 0;
    // The last step's inner iterations (Progress::iterations_in_increment).
    virtual std::int64_t iterations_in_increment() const { return 0; }
    // The failure when a curve point is not finite.
    virtual std::string divergence() const = 0;
};

class StageLoop {
public:
    StageLoop(SimulationState& s, RunObserver& observer, RunSummary& summary);

    // Runs the stages from wherever s.progress stands.
    void run(SolverStep& solver);

    // Progress from within a step (a solver's inner iterations) once the progress
    // interval has passed, rank 0's clock deciding for all. False when the run is
    // to stop (the summary says cancelled).
    bool interim_report(int stage_index, std::int64_t iterations_in_increment);

    void fail(const std::string& why);
    void cancel();

    SimulationState& state() { return s_; }
    RunObserver& observer() { return obs_; }

private:
    void start_stage(const Stage& st, SolverStep& solver);
    // After a step: the curve point and the stage's ends; false when the run failed.
    bool record_step(const Stage& st, int stage_index, SolverStep& solver, bool& done);
    // Progress, a stop, a checkpoint; false when the run is to stop.
    bool report_and_checkpoint(int stage_index, SolverStep& solver, bool done);
    void report(int stage_index, std::int64_t iterations_in_increment,
                std::chrono::steady_clock::time_point now);

    SimulationState& s_;
    RunObserver& obs_;
    RunSummary& sum_;
    std::chrono::steady_clock::time_point start_, last_report_, last_checkpoint_;
    double fraction_ = 0;               // of the whole run, after the last step
    std::int64_t checked_broken_ = -1;  // broken bonds at the last separation check
};

// What the two quasi-static solvers (adr, implicit) share: steps are load
// increments; each moves the prescribed DOFs by solver.increment x v / max|v|
// and then finds the equilibrium of the free ones.
class QuasiStaticStep : public SolverStep {
public:
    explicit QuasiStaticStep(SimulationState& s) : s_(s) {}
    const char* step_unit() const override { return "increments"; }
    void start_stage() override;
    std::string begin_stage(const Stage& st) override;
    std::int64_t stage_count() const override { return s_.progress.stage_increments; }
    std::int64_t run_count() const override { return s_.progress.load_increment; }
    std::int64_t curve_every() const override { return 1; }
    bool reports_every_step() const override { return true; }

protected:
    // Counts a new increment of the stage and of the run.
    void count_increment();
    // The residual norm an equilibrium must reach against a reaction norm (both in N):
    // solver.tolerance times the reaction, or a floor once the body has separated
    // (what the drives still hold can be ~0) or when nothing is loaded.
    double residual_goal(double reaction);

    SimulationState& s_;
    std::vector<double> delta_;  // per DOF: the drives' displacement per increment
    double vmax_ = 0;            // the fastest drive, m/s
};

}  // namespace peridyn::detail
