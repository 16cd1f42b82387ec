#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

#include "commands.hpp"
#include "events_file.hpp"
#include "peridyn/case.hpp"
#include "peridyn/output.hpp"
#include "peridyn/simulation.hpp"
#include "progress_bar.hpp"

namespace peridyn::cli {

namespace {

// SIGINT, SIGTERM: stop at the next step boundary (cancelled). SIGUSR1: the
// same, after a final checkpoint when one is cheap (a job service stopping for
// a restart; with --events only).
volatile std::sig_atomic_t interrupted = 0;
volatile std::sig_atomic_t stop_for_restart = 0;
extern "C" void on_stop_signal(int) { interrupted = 1; }
extern "C" void on_restart_signal(int) {
    stop_for_restart = 1;
    interrupted = 1;
}

// Writes damage snapshots as numbered VTU files plus a .pvd collection.
class CliObserver : public RunObserver {
public:
    CliObserver(const std::filesystem::path& dir, bool quiet, EventsFile* events)
        : dir_(dir), bar_(stderr, quiet), events_(events) {}

    void on_body_ready(const ParticleState& s) override {
        x_ = s.x, y_ = s.y, z_ = s.z;
        if (events_) events_->body(s);
    }
    void on_progress(const Progress& p) override {
        bar_.update(p);
        if (events_) events_->progress(p);
    }
    void on_curve_point(const CurvePoint& p) override {
        if (events_) events_->curve_point(p);
    }
    void on_checkpoint(const Checkpoint& c) override {
        if (events_) events_->checkpoint(c);
    }
    void on_message(const std::string& m) override {
        bar_.finish();
        std::fprintf(stderr, "warning: %s\n", m.c_str());
        if (events_) events_->message(m);
    }
    void on_snapshot(const DamageSnapshot& s) override {
        if (events_) events_->snapshot(s);  // every one the solver sends, as the server stores them
        if (!series_.empty() && series_.back().step == s.step)
            return;  // final state already written
        char name[64];
        std::snprintf(name, sizeof name, "damage_%09lld.vtu", static_cast<long long>(s.step));
        std::ofstream out(dir_ / name, std::ios::binary);
        write_vtu(out, x_, y_, z_, s.damage, s.displacement);
        series_.push_back({s.step, s.time_s, name});
    }
    bool cancel_requested() override { return interrupted != 0; }

    void write_collection() {
        std::vector<std::pair<double, std::string>> entries;
        for (const auto& e : series_) entries.emplace_back(e.time_s, e.file);
        std::ofstream out(dir_ / "damage.pvd");
        write_pvd(out, entries);
    }
    void finish() { bar_.finish(); }

private:
    struct Entry {
        std::int64_t step;
        double time_s;
        std::string file;
    };
    std::filesystem::path dir_;
    ProgressBar bar_;
    EventsFile* events_;
    std::vector<double> x_, y_, z_;
    std::vector<Entry> series_;
};

}  // namespace

int run_command(const RunCommandOptions& o) {
    CaseLimits limits;
    limits.max_particles = o.max_particles;
    const auto loaded = load_case_file(o.case_path, limits);
    if (!loaded.ok()) {
        for (const auto& e : loaded.errors) std::fprintf(stderr, "%s\n", e.to_string().c_str());
        return invalid_case;
    }
    std::error_code ec;
    std::filesystem::create_directories(o.out_dir, ec);
    if (ec) {
        std::fprintf(stderr, "cannot create %s: %s\n", o.out_dir.c_str(), ec.message().c_str());
        return io_error;
    }
    const std::filesystem::path dir(o.out_dir);
    Case c = *loaded.value;
    if (!o.solver.empty()) {
        const auto type = o.solver == "implicit" ? Solver::Type::implicit
                          : o.solver == "adr"    ? Solver::Type::adr
                                                 : Solver::Type::explicit_dynamics;
        try {
            c = with_solver(c, type);
        } catch (const std::invalid_argument& e) {
            std::fprintf(stderr, "--solver %s: %s\n", o.solver.c_str(), e.what());
            return invalid_case;
        }
    }
    if (!o.quiet) {
        std::fprintf(stderr, "%s: %lld particles, %lld bonds, ", c.name.c_str(),
                     static_cast<long long>(loaded.size.particles), static_cast<long long>(loaded.size.bonds));
        if (c.solver.type == Solver::Type::explicit_dynamics)
            std::fprintf(stderr, "dt %.4g s (stable %.4g s)\n", loaded.size.dt, loaded.size.stable_dt);
        else
            std::fprintf(stderr, "solver %s, increment %.4g m\n", to_string(c.solver.type), c.solver.increment);
    }

    std::signal(SIGINT, on_stop_signal);
    std::signal(SIGTERM, on_stop_signal);
    std::signal(SIGUSR1, on_restart_signal);
    std::unique_ptr<EventsFile> events;
    if (!o.events_path.empty()) {
        try {
            events = std::make_unique<EventsFile>(o.events_path, dir);
        } catch (const std::exception& e) {
            std::fprintf(stderr, "--events: %s\n", e.what());
            return io_error;
        }
    }
    RunOptions run_options{o.threads, 0.2};
    if (events) run_options.checkpoint_interval_s = o.checkpoint_interval_s;
    std::unique_ptr<Simulation> sim_ptr;
    std::int64_t resumed_from = -1;
    try {
        if (!o.resume_path.empty()) {
            std::ifstream in(o.resume_path, std::ios::binary);
            if (!in) {
                std::fprintf(stderr, "--resume: cannot open %s\n", o.resume_path.c_str());
                return io_error;
            }
            const Checkpoint from = Checkpoint::read(in);
            sim_ptr = std::make_unique<Simulation>(c, run_options, from);
            resumed_from = from.step;
        } else {
            sim_ptr = std::make_unique<Simulation>(c, run_options);
        }
    } catch (const std::exception& e) {
        // A checkpoint that cannot be read or belongs to another body.
        std::fprintf(stderr, "--resume %s: %s\n", o.resume_path.c_str(), e.what());
        if (events)
            events->message("the checkpoint could not be used (" + std::string(e.what()) + ")");
        return invalid_case;
    }
    Simulation& sim = *sim_ptr;
    if (events) events->start(sim.particle_count(), sim.bond_count(), resumed_from);
    CliObserver observer(dir, o.quiet, events.get());
    const RunSummary summary = sim.run(observer);
    observer.finish();
    observer.write_collection();
    if (events) {
        if (summary.status == RunSummary::Status::cancelled && stop_for_restart) {
            // The cost of the last checkpoint tells whether a final one is cheap.
            const std::int64_t bytes = 48 * sim.particle_count() + 4 * sim.bond_count();
            if (o.checkpoint_interval_s > 0 && bytes < 256LL * 1024 * 1024)
                events->checkpoint(sim.checkpoint());
        } else if (events->last_snapshot_step() != summary.steps) {
            // The final state as a snapshot, unless the solver just sent it.
            const auto s = sim.state();
            DamageSnapshot final_state;
            final_state.step = summary.steps;
            final_state.stage_index = std::max(0, static_cast<int>(c.stages.size()) - 1);
            if (!sim.curve().empty()) final_state.time_s = sim.curve().back().time_s;
            const std::size_t n = s.x.size();
            final_state.damage.resize(n);
            final_state.displacement.resize(3 * n);
            for (std::size_t i = 0; i < n; ++i) {
                final_state.damage[i] =
                    i < s.damage.size() ? static_cast<float>(s.damage[i]) : 0.0f;
                final_state.displacement[3 * i] =
                    i < s.ux.size() ? static_cast<float>(s.ux[i]) : 0.0f;
                final_state.displacement[3 * i + 1] =
                    i < s.uy.size() ? static_cast<float>(s.uy[i]) : 0.0f;
                final_state.displacement[3 * i + 2] =
                    i < s.uz.size() ? static_cast<float>(s.uz[i]) : 0.0f;
            }
            if (n > 0) events->snapshot(final_state);
        }
    }

    {
        std::ofstream out(dir / "curve.csv");
        write_curve_csv(out, c.outputs.observables, sim.curve());
    }
    {
        std::ofstream out(dir / "particles.csv");
        write_particles_csv(out, sim.state());
    }
    nlohmann::json j = summary.to_json();
    j["case"] = c.name;
    {
        std::ofstream out(dir / "summary.json");
        out << j.dump(2) << '\n';
        if (!out) {
            std::fprintf(stderr, "cannot write %s\n", (dir / "summary.json").c_str());
            return io_error;
        }
    }
    if (events) events->end(j);
    if (!o.quiet) {
        if (summary.solver == "implicit")
            std::fprintf(stderr, "%lld increments, %lld Newton iterations, %lld linear iterations, %lld factorizations\n",
                         static_cast<long long>(summary.iterations_per_increment.size()),
                         static_cast<long long>(summary.newton_iterations),
                         static_cast<long long>(summary.linear_iterations),
                         static_cast<long long>(summary.factorizations));
        std::fprintf(stderr, "%s after %lld steps in %.2f s (%.3g bond evaluations/s)\n", j["status"].get<std::string>().c_str(),
                     static_cast<long long>(summary.steps), summary.wall_s, summary.bond_evaluations_per_s);
        for (const auto& os : summary.observables)
            std::fprintf(stderr, "  %s: max force %.6g N at displacement %.6g m\n", os.name.c_str(), os.max_force_N,
                         os.displacement_at_max_m);
        if (!summary.error.empty()) std::fprintf(stderr, "error: %s\n", summary.error.c_str());
    }
    return summary.status == RunSummary::Status::succeeded ? ok : run_failed;
}

}  // namespace peridyn::cli
