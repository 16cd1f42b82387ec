#include "solver/stage_loop.hpp"

#include <algorithm>
#include <cmath>

namespace peridyn::detail {

using Clock = std::chrono::steady_clock;

namespace {

double seconds_between(Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double>(b - a).count();
}

bool finite(const CurvePoint& p) {
    for (std::size_t o = 0; o < p.force_N.size(); ++o)
        if (!std::isfinite(p.force_N[o]) || !std::isfinite(p.displacement_m[o])) return false;
    return true;
}

}  // namespace

StageLoop::StageLoop(SimulationState& s, RunObserver& observer, RunSummary& summary)
    : s_(s), obs_(observer), sum_(summary) {}

void StageLoop::fail(const std::string& why) {
    sum_.status = RunSummary::Status::failed;
    sum_.error = why;
}

void StageLoop::cancel() { sum_.status = RunSummary::Status::cancelled; }

void StageLoop::run(SolverStep& solver) {
    const auto& stages = s_.cs.stages;
    start_ = Clock::now();
    last_report_ = last_checkpoint_ = start_;
    auto& sp = s_.progress;
    for (; sp.stage < int(stages.size()); ++sp.stage, sp.started = false) {
        const int si = sp.stage;
        const Stage& st = stages[si];
        s_.begin_stage(st);
        if (!sp.started) start_stage(st, solver);
        if (const std::string why = solver.begin_stage(st); !why.empty()) return fail(why);
        bool done = false;
        while (!done) {
            if (solver.stage_count() >= st.max_steps)
                return fail("stage '" + st.name + "' reached max_steps (" +
                            std::to_string(st.max_steps) + " " + solver.step_unit() +
                            ") before its end condition");
            if (!solver.advance(*this, si)) return;
            if (!record_step(st, si, solver, done)) return;
            if (!report_and_checkpoint(si, solver, done)) return;
        }
        if (si == s_.options.stop_after_stage) {
            ++sp.stage;
            sp.started = false;
            return;
        }
    }
}

void StageLoop::start_stage(const Stage& st, SolverStep& solver) {
    auto& sp = s_.progress;
    sp.started = true;
    sp.start_displacement = st.end.type == EndCondition::Type::displacement
                                ? s_.mean_displacement(st.end.region, st.end.component)
                                : 0.0;
    sp.peak_force = 0;
    solver.start_stage();
}

bool StageLoop::record_step(const Stage& st, int si, SolverStep& solver, bool& done) {
    const std::int64_t k = solver.stage_count();
    const double stage_fraction = s_.stage_fraction(st, k, done);
    fraction_ = (si + std::min(stage_fraction, 1.0)) / double(s_.cs.stages.size());
    const std::int64_t every = solver.curve_every();
    if (k % every == 0 || done) {
        auto p = s_.curve_point(si);
        if (!finite(p)) {
            fail(solver.divergence());
            return false;
        }
        done |= s_.force_dropped(st, p);
        // Connectivity changes only where bonds broke: check every 10 curve points.
        if (!done && !st.end_on_separation[0].empty() && (k / every) % 10 == 0 &&
            s_.broken_bonds > checked_broken_) {
            checked_broken_ = s_.broken_bonds;
            if (s_.regions_separated(st.end_on_separation[0], st.end_on_separation[1])) {
                done = true;
                sum_.separated_stages.push_back(si);
            }
        }
        s_.curve.push_back(p);
        obs_.on_curve_point(p);
    }
    const auto every_snapshot = s_.cs.outputs.snapshot_every;
    if (every_snapshot > 0 && solver.run_count() % every_snapshot == 0)
        obs_.on_snapshot(s_.snapshot(si));
    return true;
}

bool StageLoop::report_and_checkpoint(int si, SolverStep& solver, bool done) {
    const bool each = solver.reports_every_step();
    if (!each && (s_.step & 15) != 0 && !done) return true;
    const auto now = Clock::now();
    bool report_due =
        each || done || seconds_between(last_report_, now) >= s_.options.progress_interval_s;
    bool checkpoint_due =
        s_.options.checkpoint_interval_s > 0 && !done &&
        seconds_between(last_checkpoint_, now) >= s_.options.checkpoint_interval_s;
    if (s_.domain.distributed()) {  // rank 0's clock decides for all
        std::int64_t due[2] = {report_due, checkpoint_due};
        s_.domain.comm.broadcast(due, 2);
        report_due = due[0] != 0, checkpoint_due = due[1] != 0;
    }
    if (report_due) {
        report(si, solver.iterations_in_increment(), now);
        // A stop asked for on the step that ends the stage does not undo that step: the
        // stage ends, and the next report (if any) stops the run. Stopping here would
        // leave a checkpoint whose resume steps once more.
        if (!done && s_.domain.comm.any(obs_.cancel_requested())) {
            cancel();
            return false;
        }
    }
    if (checkpoint_due) {
        last_checkpoint_ = now;
        // On ranks the broken-bond count is summed at curve points only; a checkpoint
        // between two of them records it as of now.
        s_.sync_broken_bonds();
        obs_.on_checkpoint(s_.checkpoint());
    }
    return true;
}

bool StageLoop::interim_report(int si, std::int64_t iterations_in_increment) {
    const auto now = Clock::now();
    std::int64_t due = seconds_between(last_report_, now) >= s_.options.progress_interval_s;
    s_.domain.comm.broadcast(&due, 1);  // rank 0's clock decides for all
    if (!due) return true;
    report(si, iterations_in_increment, now);
    if (s_.domain.comm.any(obs_.cancel_requested())) {
        cancel();
        return false;
    }
    return true;
}

void StageLoop::report(int si, std::int64_t iterations_in_increment, Clock::time_point now) {
    last_report_ = now;
    Progress p = s_.progress_report(si, fraction_, seconds_between(start_, now));
    p.iterations_in_increment = iterations_in_increment;
    obs_.on_progress(p);
}

void QuasiStaticStep::start_stage() {
    auto& sp = s_.progress;
    std::fill(s_.velocity.begin(), s_.velocity.end(), 0.0);
    sp.max_reaction = 0;
    sp.stage_increments = 0;
}

std::string QuasiStaticStep::begin_stage(const Stage& st) {
    const std::size_t ndof = s_.displacement.size();
    vmax_ = 0;
    for (std::size_t d = 0; d < ndof; ++d)
        if (s_.prescribed[d]) vmax_ = std::max(vmax_, std::fabs(s_.prescribed_velocity[d]));
    vmax_ = s_.domain.comm.max(vmax_);  // the fastest drive of every rank's particles
    delta_.assign(ndof, 0.0);
    for (std::size_t d = 0; d < ndof; ++d)
        if (s_.prescribed[d] && vmax_ > 0)
            delta_[d] = s_.cs.solver.increment * s_.prescribed_velocity[d] / vmax_;
    if (st.end.type == EndCondition::Type::displacement && vmax_ == 0 &&
        s_.progress.start_displacement != st.end.value)
        return "stage '" + st.name + "' waits for a displacement but drives nothing at a velocity";
    return {};
}

void QuasiStaticStep::count_increment() {
    ++s_.progress.stage_increments;
    ++s_.progress.load_increment;
}

double QuasiStaticStep::residual_goal(double reaction) {
    auto& sp = s_.progress;
    sp.max_reaction = std::max(sp.max_reaction, reaction);
    // A floor so an unloaded increment counts as relaxed: a force that would move a
    // particle by 1e-9 spacings against one bond of stiffness c V^2 / delta.
    const double h = s_.cs.discretization.spacing;
    const double floor = std::max(1e-9 * s_.cs.material.E * h * h, 1e-3 * sp.max_reaction);
    return s_.cs.solver.tolerance * std::max(reaction, floor);
}

}  // namespace peridyn::detail
