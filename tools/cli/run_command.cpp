#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <stdexcept>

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

    // OUT/checkpoint/: one part per rank (step-K.rank-R.bin), then manifest.json naming
    // them, written by rank 0 once every rank has written its part.
    void on_checkpoint(const Checkpoint& cp) override {
        if (checkpoint_failed_) return;
        const auto folder = dir_ / "checkpoint";
        const std::string part =
            "step-" + std::to_string(cp.step) + ".rank-" + std::to_string(rank_index()) + ".bin";
        std::error_code ec;
        std::filesystem::create_directories(folder, ec);
        bool ok = !ec;
        if (ok) {
            std::ofstream out(folder / (part + ".tmp"), std::ios::binary);
            cp.write(out);
            out.close();
            ok = bool(out);
            if (ok) std::filesystem::rename(folder / (part + ".tmp"), folder / part, ec), ok = !ec;
        }
        if (any_rank(!ok)) {
            if (writer_)
                std::fprintf(stderr,
                             "warning: cannot write a checkpoint in %s; no more are written\n",
                             folder.c_str());
            checkpoint_failed_ = true;
            return;
        }
        if (writer_) {
            nlohmann::json m = {
                {"ranks", rank_count()}, {"step", cp.step}, {"parts", nlohmann::json::array()}};
            for (int r = 0; r < rank_count(); ++r)
                m["parts"].push_back("step-" + std::to_string(cp.step) + ".rank-" +
                                     std::to_string(r) + ".bin");
            std::ofstream out(folder / "manifest.json.tmp");
            out << m.dump(1) << '\n';
            out.close();
            std::filesystem::rename(folder / "manifest.json.tmp", folder / "manifest.json", ec);
        }
        any_rank(false);  // the manifest names the new parts before the old ones go
        if (!previous_part_.empty()) std::filesystem::remove(folder / previous_part_, ec);
        previous_part_ = part;
    }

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
    bool checkpoint_failed_ = false;
    std::string previous_part_;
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
    RunOptions options{o.threads, 0.2};
    options.checkpoint_interval_s = o.checkpoint_every_s;
    if (o.resume) {
        // The parts of the last checkpoint in OUT/checkpoint, on the rank count that wrote them.
        const auto folder = dir / "checkpoint";
        std::string why;
        Checkpoint cp;
        try {
            std::ifstream in(folder / "manifest.json");
            if (!in)
                throw std::runtime_error("no checkpoint manifest " +
                                         (folder / "manifest.json").string());
            const auto m = nlohmann::json::parse(in);
            const int ranks = m.at("ranks").get<int>();
            if (ranks != rank_count())
                throw std::runtime_error("the checkpoint in " + folder.string() +
                                         " was written on " + std::to_string(ranks) +
                                         " ranks; resume it on " + std::to_string(ranks) +
                                         " (this run has " + std::to_string(rank_count()) + ")");
            const auto name = m.at("parts").at(rank_index()).get<std::string>();
            std::ifstream part(folder / name, std::ios::binary);
            if (!part)
                throw std::runtime_error("missing checkpoint part " + (folder / name).string());
            cp = Checkpoint::read(part);
            if (cp.step != m.at("step").get<std::int64_t>())
                throw std::runtime_error("checkpoint part of step " + std::to_string(cp.step) +
                                         ", manifest step " +
                                         std::to_string(m.at("step").get<std::int64_t>()));
        } catch (const std::exception& e) {
            why = e.what();
        }
        if (any_rank(!why.empty())) {
            if (!why.empty()) std::fprintf(stderr, "--resume: %s\n", why.c_str());
            return io_error;
        }
        try {
            sim = std::make_unique<Simulation>(c, options, cp);
        } catch (const std::exception& e) {
            std::fprintf(stderr, "--resume: %s\n", e.what());
            if (rank_count() > 1)
                abort_all_ranks(invalid_case);  // a part that does not fit one rank's body
            return invalid_case;
        }
        if (!quiet) std::fprintf(stderr, "resumed at step %lld\n", static_cast<long long>(cp.step));
    } else {
        try {
            sim = std::make_unique<Simulation>(c, options);
        } catch (const std::invalid_argument&
                     e) {  // the same on every rank (e.g. /solver/type on ranks)
            if (root) std::fprintf(stderr, "%s\n", e.what());
            return invalid_case;
        }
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
