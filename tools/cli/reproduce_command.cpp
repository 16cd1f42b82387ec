// peridyn reproduce: runs the study's plan (peridyn/study) on this machine and
// writes its tables, curves, plots and report.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>

#include "commands.hpp"
#include "peridyn/case.hpp"
#include "peridyn/output.hpp"
#include "peridyn/simulation.hpp"
#include "peridyn/study/study.hpp"
#include "progress_bar.hpp"

namespace peridyn::cli {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

class ReproduceObserver : public RunObserver {
public:
    ReproduceObserver(ProgressBar& bar, int index, int total, std::string name)
        : bar_(bar), index_(index), total_(total), name_(std::move(name)) {}
    void on_progress(const Progress& p) override {
        Progress q = p;
        q.fraction = (index_ + p.fraction) / total_;
        q.stage_name = name_ + ":" + p.stage_name;
        bar_.update(q);
    }
    void on_message(const std::string& m) override { messages.push_back(m); }
    std::vector<std::string> messages;

private:
    ProgressBar& bar_;
    int index_, total_;
    std::string name_;
};

void write_damage_vtu(const fs::path& path, const ParticleState& s) {
    std::vector<float> damage(s.damage.begin(), s.damage.end()), u(3 * s.x.size());
    for (std::size_t i = 0; i < s.x.size(); ++i)
        u[3 * i] = s.ux[i], u[3 * i + 1] = s.uy[i], u[3 * i + 2] = s.uz[i];
    std::ofstream out(path, std::ios::binary);
    write_vtu(out, s.x, s.y, s.z, damage, u);
}

// Damage of the middle layer (z closest to 0) as x y damage rows, for the damage maps.
void write_damage_xy(const fs::path& path, const ParticleState& s) {
    double zmid = 1e300;
    for (double z : s.z) zmid = std::fabs(z) < std::fabs(zmid) ? z : zmid;
    std::ofstream out(path);
    out << "# x_mm y_mm damage (layer z = " << zmid << " m)\n";
    for (std::size_t i = 0; i < s.x.size(); ++i)
        if (std::fabs(s.z[i] - zmid) < 1e-9)
            out << s.x[i] * 1e3 << ' ' << s.y[i] * 1e3 << ' ' << s.damage[i] << '\n';
}

bool have_gnuplot() { return std::system("command -v gnuplot >/dev/null 2>&1") == 0; }

void run_gnuplot(const fs::path& dir, const std::string& script) {
    const fs::path file = dir / "plots.gp";
    {
        std::ofstream out(file);
        out << script;
    }
    const std::string cmd = "cd '" + dir.string() + "' && gnuplot plots.gp 2> gnuplot.log";
    if (std::system(cmd.c_str()) != 0)
        std::fprintf(stderr, "warning: gnuplot failed, see %s\n", (dir / "gnuplot.log").c_str());
}

// Runs the plan's members on this machine and keeps their results.
class LocalRunner {
public:
    LocalRunner(const study::Plan& plan, const fs::path& out, int threads)
        : plan_(plan), out_(out), threads_(threads) {}

    // Where a member's result is kept (written after every finished member).
    static fs::path result_file(const fs::path& out, const study::Member& m) {
        return out / "members" / (m.key + ".json");
    }

    // --resume: reads every kept result before anything runs, so that a damaged file
    // stops the run with its name and field and changes nothing. Returns false then.
    bool read_kept() {
        for (const auto& m : plan_.members) {
            const fs::path file = result_file(out_, m);
            if (!fs::exists(file)) continue;
            try {
                std::ifstream in(file);
                const json j = json::parse(in);
                kept_[m.key] = {j.at("document"), study::member_result_from_json(j)};
            } catch (const std::exception& e) {
                std::fprintf(stderr, "%s: %s (delete the file to run %s again)\n", file.c_str(),
                             e.what(), m.label.c_str());
                return false;
            }
        }
        return true;
    }

    // A task: members run one after the other on one worker, each followed by the
    // members that need its result; the tearing cases of one pre-bend share its stage.
    struct Task {
        std::vector<const study::Member*> members;
        double cost = 0;
    };
    std::vector<Task> tasks() const {
        std::vector<Task> out;
        std::map<std::string, std::size_t> by_group;
        for (const auto& m : plan_.members) {
            if (!m.after.empty()) continue;
            const std::string group = m.prebend_group.empty() ? m.key : m.prebend_group;
            if (!by_group.count(group)) {
                by_group[group] = out.size();
                out.emplace_back();
            }
            Task& t = out[by_group[group]];
            t.members.push_back(&m);
            t.cost += m.cost;
        }
        std::stable_sort(out.begin(), out.end(),
                         [](const Task& a, const Task& b) { return a.cost > b.cost; });
        return out;
    }

    int run(const Task& task, ProgressBar& bar) {
        std::map<std::string, Checkpoint> prebend;
        for (const study::Member* m : task.members)
            if (const int rc = run_with_dependents(*m, prebend, bar); rc != ok) return rc;
        return ok;
    }

    std::map<std::string, study::MemberResult> results;

private:
    int run_with_dependents(const study::Member& m, std::map<std::string, Checkpoint>& prebend,
                            ProgressBar& bar) {
        if (const int rc = run_member(m, prebend, bar); rc != ok) return rc;
        for (const auto& d : plan_.members)
            if (d.after == m.key)
                if (const int rc = run_with_dependents(d, prebend, bar); rc != ok) return rc;
        return ok;
    }

    // A kept result stands for the member when it ran the same case and its files are there.
    bool keep(const study::Member& m, const json& document) {
        const auto k = kept_.find(m.key);
        if (k == kept_.end()) return false;
        std::vector<std::string> files;
        if (!m.curve_file.empty()) files.push_back(m.curve_file);
        if (!m.summary_file.empty()) files.push_back(m.summary_file);
        if (!m.damage_base.empty()) {
            files.push_back(m.damage_base + ".vtu");
            if (m.role == study::Role::study_case) files.push_back(m.damage_base + ".xyd");
        }
        const bool files_there = std::all_of(
            files.begin(), files.end(), [&](const std::string& f) { return fs::exists(out_ / f); });
        if (k->second.first != document || !files_there) {
            std::fprintf(stderr, "%s: %s since the earlier run; running it again\n",
                         m.label.c_str(),
                         files_there ? "the case changed" : "its output files are missing");
            return false;
        }
        std::fprintf(stderr, "%s: kept from the earlier run (%s)\n", m.label.c_str(),
                     result_file(out_, m).c_str());
        std::lock_guard lock(mutex_);
        results[m.key] = k->second.second;
        return true;
    }

    void write_result(const study::Member& m, const study::MemberResult& r, const json& document) {
        const fs::path file = result_file(out_, m), part = file.string() + ".part";
        std::error_code ec;
        fs::create_directories(file.parent_path(), ec);
        {
            std::ofstream f(part);
            f << study::member_result_to_json(r, document).dump() << '\n';
            if (!f) {
                std::fprintf(stderr, "warning: cannot write %s; --resume will run %s again\n",
                             part.c_str(), m.label.c_str());
                return;
            }
        }
        fs::rename(part, file, ec);
        if (ec)
            std::fprintf(stderr, "warning: cannot write %s (%s); --resume will run %s again\n",
                         file.c_str(), ec.message().c_str(), m.label.c_str());
    }

    int run_member(const study::Member& m, std::map<std::string, Checkpoint>& prebend,
                   ProgressBar& bar) {
        const Case* c = m.loaded.get();
        std::optional<Case> completed;
        json document = m.document;
        if (!m.after.empty()) {
            json doc;
            {
                std::lock_guard lock(mutex_);
                doc = study::complete_document(m, results.at(m.after));
            }
            document = doc;
            auto loaded = load_case(doc);
            if (!loaded.ok()) {
                for (const auto& e : loaded.errors)
                    std::fprintf(stderr, "%s: %s\n", m.label.c_str(), e.to_string().c_str());
                return invalid_case;
            }
            completed = std::move(*loaded.value);
            c = &*completed;
        }
        if (keep(m, document)) return ok;
        int index = 0, total = 1;
        if (m.role == study::Role::study_case) {
            total = 0;
            for (const auto& other : plan_.members)
                if (other.variant == m.variant && other.role == study::Role::study_case) {
                    if (&other == &m) index = total;
                    ++total;
                }
        }
        ReproduceObserver obs(bar, index, total, m.label);
        const RunOptions options{threads_, 0.5};
        const auto t0 = std::chrono::steady_clock::now();
        std::unique_ptr<Simulation> sim;
        RunSummary summary;
        if (!m.prebend_group.empty() && prebend.count(m.prebend_group)) {
            sim = std::make_unique<Simulation>(*c, options, prebend.at(m.prebend_group));
            summary = sim->run(obs);
        } else if (!m.prebend_group.empty()) {
            RunOptions first = options;
            first.stop_after_stage = 0;
            Simulation bend(*c, first);
            summary = bend.run(obs);
            if (summary.status == RunSummary::Status::succeeded) {
                prebend[m.prebend_group] = bend.checkpoint();
                sim = std::make_unique<Simulation>(*c, options, prebend.at(m.prebend_group));
                summary = sim->run(obs);
            }
        } else {
            sim = std::make_unique<Simulation>(*c, options);
            summary = sim->run(obs);
        }
        const double wall_s =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        bar.finish();
        const int width = m.role == study::Role::study_case ? 24 : 28;
        std::fprintf(stderr, "%-*s %s  %lld particles  %lld steps  %.1f s\n", width,
                     m.label.c_str(), summary.to_json()["status"].get<std::string>().c_str(),
                     static_cast<long long>(summary.particles),
                     static_cast<long long>(summary.steps), wall_s);
        for (const auto& w : obs.messages) std::fprintf(stderr, "  warning: %s\n", w.c_str());
        if (summary.status != RunSummary::Status::succeeded) {
            std::fprintf(stderr, "%s failed: %s\n", m.label.c_str(), summary.error.c_str());
            return run_failed;
        }
        const ParticleState state = sim->state();
        if (!m.curve_file.empty()) {
            std::ofstream f(out_ / m.curve_file);
            write_curve_csv(f, c->outputs.observables, sim->curve());
        }
        if (!m.damage_base.empty()) {
            write_damage_vtu(out_ / (m.damage_base + ".vtu"), state);
            if (m.role == study::Role::study_case)
                write_damage_xy(out_ / (m.damage_base + ".xyd"), state);
        }
        if (!m.summary_file.empty())
            std::ofstream(out_ / m.summary_file) << summary.to_json().dump(2) << '\n';
        study::MemberResult r = study::observe(m, std::move(summary), sim->curve(), state, wall_s);
        write_result(m, r, document);
        std::lock_guard lock(mutex_);
        results[m.key] = std::move(r);
        return ok;
    }

    const study::Plan& plan_;
    fs::path out_;
    int threads_;
    std::mutex mutex_;
    std::map<std::string, std::pair<json, study::MemberResult>> kept_;
};

// Runs tasks on `jobs` workers (each simulation on its own threads); the first failure
// stops the tasks not yet started and is returned.
int run_tasks(LocalRunner& runner, const std::vector<LocalRunner::Task>& tasks, int jobs) {
    std::atomic<std::size_t> next{0};
    std::atomic<int> failed{ok};
    auto worker = [&] {
        ProgressBar bar(stderr, jobs > 1);
        for (std::size_t k; failed == ok && (k = next++) < tasks.size();)
            if (const int rc = runner.run(tasks[k], bar); rc != ok) failed = rc;
    };
    std::vector<std::thread> pool;
    for (int w = 1; w < jobs; ++w) pool.emplace_back(worker);
    worker();
    for (auto& t : pool) t.join();
    return failed;
}

// The gnuplot script of the study's figures, from the files the run wrote.
std::string plot_script(const study::Plan& plan, const study::Analysis& analysis,
                        const fs::path& out) {
    std::ostringstream gp;
    gp << "set terminal pngcairo size 900,600 noenhanced\nset datafile separator ','\nset key "
          "autotitle columnhead\n"
       << "set grid\n";
    auto plot = [&](const std::string& png, const std::string& title, const std::string& xl,
                    const fs::path& dir,
                    const std::vector<std::pair<std::string, std::string>>& series,
                    const std::string& xcol, const std::string& ycol, double xsign) {
        bool any_series = false;
        for (const auto& [file, label] : series) any_series |= fs::exists(dir / file);
        if (!any_series) return;
        const std::string rel = fs::relative(dir, out).generic_string();
        gp << "set output '" << png << "'\nset title '" << title << "'\nset xlabel '" << xl
           << "'\nset ylabel 'force (N)'\nplot ";
        bool first = true;
        for (const auto& [file, label] : series) {
            if (!fs::exists(dir / file)) continue;
            gp << (first ? "" : ", ") << "'" << rel << "/" << file << "' using (" << xsign
               << "*1000*column('" << xcol << "')):(abs(column('" << ycol
               << "'))) with lines lw 2 title '" << label << "'";
            first = false;
        }
        gp << "\n";
    };
    for (const auto& name : plan.variants) {
        const std::string sfx = study::Plan::suffix(name),
                          in = name == "main" ? "" : " (" + name + ")";
        const fs::path curves = out / study::Plan::curves_dir(name);
        plot("mode1-mixed" + sfx + ".png", "SCB bending: apex force vs apex displacement" + in,
             "apex displacement -Delta_y (mm)", curves,
             {{"scb-mode1.csv", "mode I"}, {"scb-mixed.csv", "mixed mode"}},
             "apex_Fy_displacement_m", "apex_Fy_force_N", -1);
        std::vector<std::pair<std::string, std::string>> tx, tzs;
        for (int dy = 0; dy < 4; ++dy) {
            tx.push_back({"tear-x-dy" + std::to_string(dy) + ".csv",
                          "Delta_y = " + std::to_string(dy) + " mm"});
            tzs.push_back({"tear-z-dy" + std::to_string(dy) + ".csv",
                           "Delta_y = " + std::to_string(dy) + " mm"});
        }
        tzs.push_back({"tear-z-confined.csv", "confined (u_x = 0)"});
        plot("tear-x" + sfx + ".png", "In-plane tearing: F_x at the right support vs Delta_x" + in,
             "Delta_x (mm)", curves, tx, "right_support_Fx_displacement_m",
             "right_support_Fx_force_N", 1);
        plot("tear-z" + sfx + ".png", "Through-thickness tearing: F_z vs Delta_z" + in,
             "Delta_z (mm)", curves, tzs, "right_support_Fz_displacement_m",
             "right_support_Fz_force_N", -1);
    }
    if (study::find_table(analysis, "mixed-sweep")) {
        gp << "set output 'mixed-sweep.png'\nset title 'Mixed mode: crack angle and MTS kink "
              "angle vs left "
              "support'\nset xlabel 'left support x (mm)'\nset ylabel 'angle (deg)'\nset key "
              "top left\nplot ";
        bool first = true;
        for (const auto& name : plan.variants) {
            if (!study::validation(analysis, name).contains("mixed")) continue;
            const std::string sel = "(strcol(1) eq '" + name + "' ? column(";
            // The crack angle where the crack runs its fit length (columns 7 and 8).
            gp << (first ? "" : ", ") << "'mixed-sweep.csv' using 2:(strcol(1) eq '" << name
               << "' && column(7) >= column(8) ? column("
               << "6) : NaN) with linespoints lw 2 pt 7 title 'crack angle, " << name
               << "', 'mixed-sweep.csv' using 2:" << sel
               << "5) : NaN) with linespoints lw 2 dt 2 pt 6 title 'MTS kink angle, " << name
               << "'";
            first = false;
        }
        gp << "\nset key default\n";
    }
    gp << "set datafile separator whitespace\nunset key\nset size ratio -1\nset palette "
          "defined (0 '#2040a0', 0.5 '#f0e040', 1 '#c01010')\n"
       << "set cbrange [0:1]\nset xlabel 'x (mm)'\nset ylabel 'y (mm)'\n";
    for (const auto& name : plan.variants)
        for (const auto& m : plan.members) {
            if (m.variant != name || m.role != study::Role::study_case) continue;
            gp << "set output '" << m.damage_base << ".png'\nset title 'damage, " << m.case_name
               << " " << name << ", middle layer, final state'\nplot '" << m.damage_base
               << ".xyd' using 1:2:3 with points pt 7 ps 0.6 lc palette\n";
        }
    return gp.str();
}

}  // namespace

int reproduce_command(const ReproduceOptions& o) {
    const fs::path out(o.out_dir);
    std::error_code ec;
    fs::create_directories(out / "curves", ec);
    fs::create_directories(out / "damage", ec);
    for (const auto& name : o.study.variants) {
        fs::create_directories(out / "curves" / name, ec);
        fs::create_directories(out / "damage" / name, ec);
    }
    if (ec) {
        std::fprintf(stderr, "cannot create %s: %s\n", o.out_dir.c_str(), ec.message().c_str());
        return io_error;
    }
    study::Plan plan;
    try {
        plan = study::plan_reproduce(o.study);
    } catch (const study::PlanError& e) {
        std::fprintf(stderr, "%s\n", e.what());
        return e.kind == study::PlanError::Kind::io ? io_error : invalid_case;
    }

    const auto t_all = std::chrono::steady_clock::now();
    LocalRunner runner(plan, out, o.threads);
    if (o.resume && !runner.read_kept()) return invalid_case;
    if (const int rc = run_tasks(runner, runner.tasks(), std::max(1, o.jobs)); rc != ok) return rc;
    const double runs_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_all).count();
    const auto analysis = study::analyse(plan, runner.results);
    for (const auto& [path, content] : study::files(*analysis))
        std::ofstream(out / path) << content;
    if (have_gnuplot()) run_gnuplot(out, plot_script(plan, *analysis, out));
    const double total_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_all).count();
    std::ofstream(out / "report.md") << study::report(*analysis, {total_s, runs_s, o.jobs});
    std::fprintf(stderr, "wrote %s (total %.0f s)\n", (out / "report.md").c_str(), total_s);
    return ok;
}

}  // namespace peridyn::cli
