#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

#include "commands.hpp"
#include "peridyn/case.hpp"
#include "peridyn/output.hpp"
#include "peridyn/ranks.hpp"
#include "peridyn/simulation.hpp"
#include "progress_bar.hpp"

namespace peridyn::cli {

namespace {

volatile std::sig_atomic_t interrupted = 0;
extern "C" void on_sigint(int) { interrupted = 1; }

// Writes damage snapshots as numbered VTU files plus a .pvd collection (on
// several ranks, rank 0 does, from the gathered state; the others write nothing).
class CliObserver : public RunObserver {
public:
    CliObserver(const std::filesystem::path& dir, bool quiet, bool writer)
        : dir_(dir), bar_(stderr, quiet || !writer), writer_(writer) {}

    void on_body_ready(const ParticleState& s) override { x_ = s.x, y_ = s.y, z_ = s.z; }
    void on_progress(const Progress& p) override { bar_.update(p); }
    void on_message(const std::string& m) override {
        if (!writer_) return;
        bar_.finish();
        std::fprintf(stderr, "warning: %s\n", m.c_str());
    }
    void on_snapshot(const DamageSnapshot& s) override {
        if (!writer_) return;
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
        if (!writer_) return;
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
    bool writer_;
    std::vector<double> x_, y_, z_;
    std::vector<Entry> series_;
};

}  // namespace

int run_command(const RunCommandOptions& o) {
    // Every rank reads the case and reaches the same verdict; rank 0 speaks and writes.
    const bool root = rank_index() == 0;
    const bool quiet = o.quiet || !root;
    CaseLimits limits;
    limits.max_particles = o.max_particles;
    const auto loaded = load_case_file(o.case_path, limits);
    if (!loaded.ok()) {
        if (root)
            for (const auto& e : loaded.errors) std::fprintf(stderr, "%s\n", e.to_string().c_str());
        return invalid_case;
    }
    std::error_code ec;
    if (root) std::filesystem::create_directories(o.out_dir, ec);
    if (any_rank(bool(ec))) {
        if (root)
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
            if (root) std::fprintf(stderr, "--solver %s: %s\n", o.solver.c_str(), e.what());
            return invalid_case;
        }
    }
    if (!quiet) {
        if (rank_count() > 1) std::fprintf(stderr, "%d ranks\n", rank_count());
        std::fprintf(stderr, "%s: %lld particles, %lld bonds, ", c.name.c_str(),
                     static_cast<long long>(loaded.size.particles),
                     static_cast<long long>(loaded.size.bonds));
        if (c.solver.type == Solver::Type::explicit_dynamics)
            std::fprintf(stderr, "dt %.4g s (stable %.4g s)\n", loaded.size.dt,
                         loaded.size.stable_dt);
        else
            std::fprintf(stderr, "solver %s, increment %.4g m\n", to_string(c.solver.type),
                         c.solver.increment);
    }

    std::signal(SIGINT, on_sigint);
    std::unique_ptr<Simulation> sim;
    try {
        sim = std::make_unique<Simulation>(c, RunOptions{o.threads, 0.2});
    } catch (
        const std::invalid_argument& e) {  // the same on every rank (e.g. /solver/type on ranks)
        if (root) std::fprintf(stderr, "%s\n", e.what());
        return invalid_case;
    }
    CliObserver observer(dir, o.quiet, root);
    RunSummary summary;
    ParticleState final_state;
    try {
        summary = sim->run(observer);
        final_state = sim->state();  // gathered on rank 0
    } catch (const std::exception& e) {
        // One rank failing alone would leave the others waiting in a collective.
        std::fprintf(stderr, "rank %d: %s\n", rank_index(), e.what());
        abort_all_ranks(run_failed);
    }
    observer.finish();
    observer.write_collection();
    if (!root) return summary.status == RunSummary::Status::succeeded ? ok : run_failed;

    {
        std::ofstream out(dir / "curve.csv");
        write_curve_csv(out, c.outputs.observables, sim->curve());
    }
    {
        std::ofstream out(dir / "particles.csv");
        write_particles_csv(out, final_state);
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
    if (!quiet) {
        if (summary.solver == "implicit")
            std::fprintf(stderr,
                         "%lld increments, %lld Newton iterations, %lld linear iterations, %lld "
                         "factorizations\n",
                         static_cast<long long>(summary.iterations_per_increment.size()),
                         static_cast<long long>(summary.newton_iterations),
                         static_cast<long long>(summary.linear_iterations),
                         static_cast<long long>(summary.factorizations));
        std::fprintf(stderr, "%s after %lld steps in %.2f s (%.3g bond evaluations/s)\n",
                     j["status"].get<std::string>().c_str(), static_cast<long long>(summary.steps),
                     summary.wall_s, summary.bond_evaluations_per_s);
        for (const auto& os : summary.observables)
            std::fprintf(stderr, "  %s: max force %.6g N at displacement %.6g m\n", os.name.c_str(),
                         os.max_force_N, os.displacement_at_max_m);
        if (!summary.error.empty()) std::fprintf(stderr, "error: %s\n", summary.error.c_str());
    }
    return summary.status == RunSummary::Status::succeeded ? ok : run_failed;
}

}  // namespace peridyn::cli
