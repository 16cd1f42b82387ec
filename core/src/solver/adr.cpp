// Adaptive dynamic relaxation (Kilic & Madenci 2010, Theor. Appl. Fract. Mech. 53):
// the static solution of each load increment as the steady state of a
// fictitiously damped, fictitiously massive system with unit time step.
//   lambda_ii >= 1/4 dt^2 sum_j |K_ij|         (Gerschgorin bound of the bond stiffness)
//   v^{n+1/2} = ((2 - c^n dt) v^{n-1/2} + 2 dt F^n / lambda) / (2 + c^n dt)
//   u^{n+1}   = u^n + dt v^{n+1/2}
//   c^n = 2 sqrt(u^T K1 u / u^T u),  K1_ii = -(F_i^n - F_i^{n-1}) / (lambda_ii dt v_i^{n-1/2})
// Drives advance by a fixed displacement each increment (all drives of a stage
// keep their relative rates), then the free degrees of freedom relax until the
// residual force norm is below tolerance x the reaction force norm. Bonds do
// not break during the fictitious motion (its overshoot would break them
// early): at each equilibrium every bond beyond s0 breaks and the increment
// relaxes again, until an equilibrium breaks nothing.
#include <algorithm>
#include <chrono>
#include <cmath>

#include "simulation_impl.hpp"

namespace peridyn::detail {

namespace {

using Clock = std::chrono::steady_clock;

std::vector<double> fictitious_density(const SimulationState& s) {
    const std::int64_t n = s.body.size();
    if (s.lps) {
        // lambda_ii >= 1/4 sum_j |K_ij| with the row sum bounded by 2 S_i (lps_stiffness_sum:
        // direction cosines bounded by 1), the same for the three components.
        const auto S = s.stiffness_bound();
        std::vector<double> lambda(3 * n);
        for (std::int64_t i = 0; i < n; ++i)
            for (int m = 0; m < 3; ++m) lambda[3 * i + m] = std::max(0.5 * S[i], 1e-300);
        return lambda;
    }
    const double c = s.force.micromodulus();
    std::vector<double> lambda(3 * n, 0.0);
    for (std::int64_t i = 0; i < n; ++i) {
        s.bonds.for_each_in_row(i, [&](std::int64_t b, std::int32_t j) {
            const double L = s.bonds.length0_of(b);
            const double k = c / L * s.bonds.weight_of(b, i, j);
            double e[3], l1 = 0;
            for (int m = 0; m < 3; ++m) {
                e[m] = std::fabs(s.body.reference[3 * j + m] - s.body.reference[3 * i + m]) / L;
                l1 += e[m];
            }
            // Row m of the bond's 3x3 block k n n^T appears twice in row (i, m): at i and at j.
            for (int m = 0; m < 3; ++m) {
                lambda[3 * i + m] += 2 * k * e[m] * l1 * s.body.volume[j];
                lambda[3 * j + m] += 2 * k * e[m] * l1 * s.body.volume[i];
            }
        });
    }
    // In force-density units (divide the equation by nothing: F is a force density here).
    for (auto& l : lambda) l = std::max(0.25 * l, 1e-300);
    return lambda;
}

}  // namespace

void run_adr(SimulationState& s, RunObserver& observer, RunSummary& summary) {
    const auto& stages = s.cs.stages;
    const std::int64_t ndof = static_cast<std::int64_t>(s.displacement.size());
    // Sums run over this rank's own degrees of freedom (all of them on one rank).
    const Domain& domain = s.domain;
    const Comm& comm = domain.comm;
    const auto lambda = fictitious_density(s);
    std::vector<double> previous_force(ndof, 0.0);
    const double tol = s.cs.solver.tolerance;
    // A floor so an unloaded increment counts as relaxed: a force that would move a
    // particle by 1e-9 spacings against one bond of stiffness c V^2 / delta.
    const double h = s.cs.discretization.spacing;
    const auto start = Clock::now();
    auto last_report = start, last_checkpoint = start;
    double last_fraction = 0;
    auto& sp = s.progress;

    for (; sp.stage < int(stages.size()); ++sp.stage, sp.started = false) {
        const int si = sp.stage;
        const Stage& st = stages[si];
        s.begin_stage(st);
        double vmax = 0;
        const std::vector<double> delta = s.increment_displacement(vmax);
        if (!sp.started) s.start_quasi_static_stage(st);
        if (st.end.type == EndCondition::Type::displacement && vmax == 0 &&
            sp.start_displacement != st.end.value) {
            summary.status = RunSummary::Status::failed;
            summary.error =
                "stage '" + st.name + "' waits for a displacement but drives nothing at a velocity";
            return;
        }
        bool done = false;
        while (!done) {
            if (sp.stage_increments >= st.max_steps) {
                summary.status = RunSummary::Status::failed;
                summary.error = "stage '" + st.name + "' reached max_steps (" +
                                std::to_string(st.max_steps) +
                                " increments) before its end condition";
                return;
            }
            ++sp.stage_increments;
            ++sp.load_increment;
            const std::int64_t increment = sp.load_increment;
            for (std::int64_t d = 0; d < ndof; ++d) {
                if (!s.prescribed[d]) continue;
                s.displacement[d] += delta[d];
                s.position[d] = s.body.reference[d] + s.displacement[d];
            }
            s.compute_forces(false);

            std::int64_t iterations = 0;
            bool first = true;
            bool converged = false;
            while (iterations < s.cs.solver.max_iterations) {
                // Damping from the local Rayleigh quotient of the diagonal stiffness.
                double num = 0, den = 0;
                if (!first) {
                    for (std::int64_t d = 0; d < ndof; ++d) {
                        if (s.prescribed[d] || s.velocity[d] == 0.0 || !domain.owns(d / 3))
                            continue;
                        const double k1 =
                            -(s.force_density[d] - previous_force[d]) / (lambda[d] * s.velocity[d]);
                        num += s.displacement[d] * k1 * s.displacement[d];
                        den += s.displacement[d] * s.displacement[d];
                    }
                }
                if (comm.distributed()) {
                    double v[2] = {num, den};
                    comm.sum(v, 2);
                    num = v[0], den = v[1];
                }
                double cn = (den > 0 && num > 0) ? 2.0 * std::sqrt(num / den) : 0.0;
                cn = std::min(cn, 1.99);
                for (std::int64_t d = 0; d < ndof; ++d) {
                    if (s.prescribed[d]) continue;
                    const double F = s.force_density[d];
                    if (first)
                        s.velocity[d] = 0.5 * F / lambda[d];
                    else
                        s.velocity[d] =
                            ((2.0 - cn) * s.velocity[d] + 2.0 * F / lambda[d]) / (2.0 + cn);
                    s.displacement[d] += s.velocity[d];
                    s.position[d] = s.body.reference[d] + s.displacement[d];
                }
                first = false;
                // compute_forces rewrites every entry of force_density, so the old array can be
                // reused.
                previous_force.swap(s.force_density);
                s.compute_forces(false);  // bonds break only at equilibrium, below
                ++iterations;
                ++s.step;

                // Residual on free DOFs against the reaction on prescribed DOFs, both in N.
                double residual = 0, reaction = 0;
                for (std::int64_t d = 0; d < ndof; ++d) {
                    if (!domain.owns(d / 3)) continue;
                    const double f = s.force_density[d] * s.body.volume[d / 3];
                    (s.prescribed[d] ? reaction : residual) += f * f;
                }
                if (comm.distributed()) {
                    double v[2] = {residual, reaction};
                    comm.sum(v, 2);
                    residual = v[0], reaction = v[1];
                }
                residual = std::sqrt(residual);
                reaction = std::sqrt(reaction);
                // Once the body has separated, what the drives still hold can be ~0: judge
                // against the largest reaction of the stage so far as well.
                sp.max_reaction = std::max(sp.max_reaction, reaction);
                const double floor =
                    std::max(1e-9 * s.cs.material.E * h * h, 1e-3 * sp.max_reaction);
                if (residual <= tol * std::max(reaction, floor)) {
                    // Equilibrium: break what is over-stretched and relax again, until nothing
                    // breaks.
                    std::int64_t newly = s.force.break_overstretched(s.bonds, s.position);
                    if (comm.distributed()) {
                        if (newly > 0) s.account_breaks();
                        newly = comm.sum(newly);  // > 0 when a bond broke on any rank
                    }
                    if (newly == 0) {
                        converged = true;
                        break;
                    }
                    if (comm.distributed())
                        s.sync_broken_bonds();
                    else
                        s.broken_bonds += newly;
                    s.compute_forces(false);
                    first = true;
                }
                if ((iterations & 63) == 0) {
                    const auto now = Clock::now();
                    std::int64_t due = std::chrono::duration<double>(now - last_report).count() >=
                                       s.options.progress_interval_s;
                    comm.broadcast(&due, 1);  // rank 0's clock decides for all
                    if (due) {
                        last_report = now;
                        Progress p = s.progress_report(
                            si, last_fraction, std::chrono::duration<double>(now - start).count());
                        p.iterations_in_increment = iterations;
                        observer.on_progress(p);
                        if (comm.any(observer.cancel_requested())) {
                            summary.status = RunSummary::Status::cancelled;
                            return;
                        }
                    }
                }
            }
            s.iterations_per_increment.push_back(iterations);
            if (!converged)
                observer.on_message("increment " + std::to_string(increment) + " of stage '" +
                                    st.name + "' did not relax within " +
                                    std::to_string(iterations) + " iterations");

            const double stage_fraction = s.stage_fraction(st, sp.stage_increments, done);
            auto p = s.curve_point(si);
            done |= s.force_dropped(st, p);
            for (double f : p.force_N)
                if (!std::isfinite(f)) {
                    summary.status = RunSummary::Status::failed;
                    summary.error =
                        "the relaxation diverged in increment " + std::to_string(increment);
                    return;
                }
            s.curve.push_back(p);
            observer.on_curve_point(p);
            if (s.cs.outputs.snapshot_every > 0 && increment % s.cs.outputs.snapshot_every == 0)
                observer.on_snapshot(s.snapshot(si));

            last_fraction = (si + std::min(stage_fraction, 1.0)) / double(stages.size());
            Progress pr = s.progress_report(
                si, last_fraction, std::chrono::duration<double>(Clock::now() - start).count());
            pr.iterations_in_increment = iterations;
            observer.on_progress(pr);
            // A stop on the increment that ends the stage lets the stage end (as explicit).
            if (!done && comm.any(observer.cancel_requested())) {
                summary.status = RunSummary::Status::cancelled;
                return;
            }
            const auto now = Clock::now();
            std::int64_t checkpoint_due =
                s.options.checkpoint_interval_s > 0 && !done &&
                std::chrono::duration<double>(now - last_checkpoint).count() >=
                    s.options.checkpoint_interval_s;
            comm.broadcast(&checkpoint_due, 1);  // rank 0's clock decides for all
            if (checkpoint_due) {
                last_checkpoint = now;
                observer.on_checkpoint(s.checkpoint());
            }
        }
        if (si == s.options.stop_after_stage) {
            ++sp.stage;
            sp.started = false;
            return;
        }
    }
}

}  // namespace peridyn::detail
