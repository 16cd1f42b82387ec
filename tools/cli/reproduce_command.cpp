// peridyn reproduce: runs every study case and writes the tables, curves,
// plots and the report that compare them with the study (model.md).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <numbers>
#include <sstream>
#include <thread>

#include "commands.hpp"
#include "peridyn/case.hpp"
#include "peridyn/crack_path.hpp"
#include "peridyn/output.hpp"
#include "peridyn/pmb.hpp"
#include "peridyn/simulation.hpp"
#include "progress_bar.hpp"

namespace peridyn::cli {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// The study's Table 1 (model.md).
struct StudyRow {
    int dy_mm;
    double dx_stage1_mm, dx_at_max_mm, max_fx_N;
};
constexpr StudyRow study_table1[] = {
    {0, 0.00, 3.36, 827}, {1, 0.59, 3.44, 811}, {2, 1.43, 3.57, 754}, {3, 2.26, 4.36, 689}};

struct CaseRun {
    std::string name;
    json document;
    Case c;
    RunSummary summary;
    std::vector<CurvePoint> curve;
    ParticleState final_state;
    double wall_s = 0;
    double cost = 0;  // estimated bond evaluations, to start the longest runs first
};

// Coarsens a study case by `factor` in spacing; grips keep 2.5 spacings, layers stay 3.
json coarsen(json doc, double factor) {
    auto& d = doc["discretization"];
    const double h = d["spacing"].get<double>() * factor;
    d["spacing"] = h;
    if (d.contains("thickness") && d["thickness"].contains("layer_spacing"))
        d["thickness"]["layer_spacing"] = d["thickness"]["layer_spacing"].get<double>() * factor;
    for (auto& [name, r] : doc["regions"].items())
        if (r.contains("radius")) r["radius"] = r["radius"].get<double>() * factor;
    if (doc["solver"].contains("dt"))
        doc["solver"].erase("dt");  // the coarse body's own stable step
    return doc;
}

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

void print_errors(const std::string& label, const std::vector<CaseError>& errors) {
    for (const auto& e : errors)
        std::fprintf(stderr, "%s: %s\n", label.c_str(), e.to_string().c_str());
}

// One line per finished run (status, size, time, padded to `width`) and its
// warnings; false when it did not succeed, after saying why.
bool report_run(const CaseRun& r, int width, const ReproduceObserver& obs) {
    std::fprintf(stderr, "%-*s %s  %lld particles  %lld steps  %.1f s\n", width, r.name.c_str(),
                 r.summary.to_json()["status"].get<std::string>().c_str(),
                 static_cast<long long>(r.summary.particles),
                 static_cast<long long>(r.summary.steps), r.wall_s);
    for (const auto& m : obs.messages) std::fprintf(stderr, "  warning: %s\n", m.c_str());
    if (r.summary.status == RunSummary::Status::succeeded) return true;
    std::fprintf(stderr, "%s failed: %s\n", r.name.c_str(), r.summary.error.c_str());
    return false;
}

// The through-thickness tearing cases, in the order of the report's tables.
const std::vector<std::string> tear_z_cases = {"tear-z-dy0", "tear-z-dy1", "tear-z-dy2",
                                               "tear-z-dy3", "tear-z-confined"};

std::size_t observable_index(const Case& c, const std::string& name) {
    for (std::size_t k = 0; k < c.outputs.observables.size(); ++k)
        if (c.outputs.observables[k].name == name) return k;
    throw std::runtime_error("case " + c.name + " has no observable " + name);
}

struct Peak {
    double force_N = 0, displacement_m = 0;
    std::size_t index = 0;
};

// Largest |force| among curve points of stage `stage` (or all, stage < 0).
Peak peak_of(const std::vector<CurvePoint>& curve, std::size_t o, int stage) {
    Peak p;
    for (std::size_t k = 0; k < curve.size(); ++k) {
        if (stage >= 0 && curve[k].stage_index != stage) continue;
        if (std::fabs(curve[k].force_N[o]) > std::fabs(p.force_N)) {
            p.force_N = curve[k].force_N[o];
            p.displacement_m = curve[k].displacement_m[o];
            p.index = k;
        }
    }
    return p;
}

// Table 1's quantities of one in-plane tearing run: Delta_x at the end of the
// pre-bend stage and the tearing stage's peak of F_x.
struct TearXRow {
    double dx_stage1_m = 0;
    Peak peak;
    double fx_first_N = 0;  // |F_x| at the tearing stage's first curve point: the drive's jolt
};
TearXRow tear_x_row(const Case& c, const std::vector<CurvePoint>& curve, std::size_t o) {
    TearXRow row;
    const int tear_stage = int(c.stages.size()) - 1;
    for (const auto& p : curve)
        if (p.stage_index == tear_stage - 1) row.dx_stage1_m = p.displacement_m[o];
    row.peak = peak_of(curve, o, tear_stage);
    for (const auto& p : curve)
        if (p.stage_index == tear_stage) {
            row.fx_first_N = std::fabs(p.force_N[o]);
            break;
        }
    return row;
}

// Linear interpolation of |force| at |displacement| = target within a stage; NaN if not reached.
double force_at(const std::vector<CurvePoint>& curve, std::size_t o, int stage, double target) {
    for (std::size_t k = 1; k < curve.size(); ++k) {
        if (curve[k].stage_index != stage || curve[k - 1].stage_index != stage) continue;
        const double a = std::fabs(curve[k - 1].displacement_m[o]),
                     b = std::fabs(curve[k].displacement_m[o]);
        if ((a - target) * (b - target) <= 0 && a != b) {
            const double t = (target - a) / (b - a);
            return std::fabs(curve[k - 1].force_N[o]) * (1 - t) +
                   std::fabs(curve[k].force_N[o]) * t;
        }
    }
    return std::nan("");
}

// The through-thickness tearing quantities of one run: the tearing stage's
// peak of F_z, F_z at Delta_z = 20 mm, and the three zones from the damage
// history: no crack until the first bond broken in the tearing stage, crack
// propagation until the supports are no longer joined by any chain of intact
// bonds (the stage's end_on_separation), complete separation after that. A run
// that does not separate reaches the stage's end (Delta_z = 120 mm): then
// separation_m is that end and `separated` is false.
struct TearZRow {
    Peak peak;
    double fz_at_20mm_N = 0, no_crack_until_m = 0, separation_m = 0;
    bool separated = false;
};
TearZRow tear_z_row(const CaseRun& r) {
    const Case& c = r.c;
    const auto& curve = r.curve;
    TearZRow row;
    const auto o = observable_index(c, "right_support_Fz");
    const int tear_stage = int(c.stages.size()) - 1;
    row.peak = peak_of(curve, o, tear_stage);
    row.fz_at_20mm_N = force_at(curve, o, tear_stage, 0.020);
    std::int64_t broken_at_start = -1;
    double first_break = std::nan(""), end = 0;
    for (std::size_t k = 0; k < curve.size(); ++k) {
        const auto& q = curve[k];
        if (q.stage_index != tear_stage) continue;
        if (broken_at_start < 0) broken_at_start = k > 0 ? curve[k - 1].broken_bonds : 0;
        if (std::isnan(first_break) && q.broken_bonds > broken_at_start)
            first_break = std::fabs(q.displacement_m[o]);
        end = std::fabs(q.displacement_m[o]);
    }
    const auto& sep = r.summary.separated_stages;
    row.separated = std::find(sep.begin(), sep.end(), tear_stage) != sep.end();
    row.no_crack_until_m = std::isnan(first_break) ? end : first_break;
    row.separation_m = end;
    return row;
}

std::string num(double v, int precision = 4) {
    if (!std::isfinite(v)) return "n/a";
    std::ostringstream os;
    os.precision(precision);
    os << v;
    return os.str();
}

std::string fixed(double v, int decimals) {
    if (!std::isfinite(v)) return "n/a";
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
    if (buf[0] == '-' && std::strspn(buf + 1, "0.") == std::strlen(buf + 1))
        return buf + 1;  // no "-0.0"
    return buf;
}

void write_curve(const fs::path& path, const CaseRun& r) {
    std::ofstream out(path);
    write_curve_csv(out, r.c.outputs.observables, r.curve);
}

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

// The study as written (its Fig. 4 and its stated discretization): the rate of
// the loaded particles at step 500, 1.29e-6 m in 75 us = 17.2 mm/s, over the
// stated 2 mm/min; and its time step.
constexpr double kStudyRateScale = 516;
constexpr double kStudyDt = 0.15e-6;
// Where the mixed-mode sweep puts the left support, mm (the case's own is -15).
constexpr double sweep_left_support_mm[] = {-45, -30, -15, -7.5, -3.75};

// Mode mixity at the notch tip of a bending run: the case again, stopped at 40% of
// its peak's apex displacement (before the crack starts), and the mean sliding /
// opening across the notch within 3 spacings below its tip.
struct Mixity {
    NotchTipMixity m;
    double kink_deg = 0, apex_mm = 0;
    std::int64_t broken = 0;
    bool measured = false;
};

// One run of the mixed-mode sweep.
struct SweepRun {
    double x_mm = 0;
    CaseRun run;  // empty name: the variant's own scb-mixed run
    Mixity mixity;
};

// One set of the study's cases run one way: the main runs, or a variant of them.
struct Variant {
    std::string name;    // "main", "literal"
    std::string suffix;  // appended to table and file names: "", "-literal"
    fs::path curves, damage;
    std::vector<CaseRun> runs;
    json validation;
    double total_s = 0;
    // The report's pieces.
    std::string bending_md, mixity_md, t1md, tzmd;
    std::vector<double> max_fx;
    std::map<std::string, TearZRow> tear_z;
    std::map<std::string, Mixity> mixity;  // per bending case
    std::vector<SweepRun> sweep;           // one per sweep_left_support_mm
    json dt_check;                         // the curve at the study's dt against the stable step's
    CaseRun* find(const std::string& case_name) {
        for (auto& r : runs)
            if (r.name == case_name) return &r;
        return nullptr;
    }
};

// The literal variant of a main case document: 3 layers t/3 apart (unbonded:
// when the horizon reaches t/3, as at the quick spacing, 1.1 horizons apart),
// volume h*h*t/3, no surface correction, no damping, the study's loading rate
// for every stage. The time step is the stable step's 0.8, not the study's 0.15 us:
// at the study's spacing that is 0.71 us, and 0.15 us would take 4.7 times the
// steps; dt_check shows what the smaller step changes.
json literal_document(json doc) {
    auto& d = doc["discretization"];
    const double t = doc["geometry"]["thickness"].get<double>();
    const double horizon = d.contains("horizon")
                               ? d["horizon"].get<double>()
                               : d["spacing"].get<double>() * d.value("horizon_factor", 3.0);
    const double pitch = t / 3 > horizon ? t / 3 : 1.1 * horizon;
    d["thickness"] = {{"mode", "layers"}, {"layers", 3}, {"layer_spacing", pitch}};
    d["surface_correction"] = "none";
    auto& sv = doc["solver"];
    const double rate = sv.value("rate_scale", 1.0);
    sv["rate_scale"] = kStudyRateScale;
    sv["damping"] = 0;
    sv.erase("dt");
    // The same curve resolution in displacement as the main run, and room for the steps.
    const double every = doc["outputs"].value("curve_every", 100) * rate / kStudyRateScale;
    doc["outputs"]["curve_every"] = std::max<std::int64_t>(1, std::llround(every));
    for (auto& st : doc["stages"]) st["max_steps"] = 1000000000;
    return doc;
}

// A case of the study, loaded: errors printed, nothing run.
int load_run(const json& doc, const std::string& name, const std::string& label, CaseRun& r) {
    auto loaded = load_case(doc);
    if (!loaded.ok()) {
        print_errors(label, loaded.errors);
        return invalid_case;
    }
    r = {name, doc, *loaded.value, {}, {}, {}, 0, 0};
    // Steps: each stage's travel at its fastest drive, over the time step; times bonds.
    double steps = 0;
    for (const auto& st : r.c.stages) {
        double v = 0;
        for (const auto& d : st.drives)
            v = std::max(v, std::fabs(d.velocity) * r.c.solver.rate_scale);
        if (st.end.type == EndCondition::Type::displacement && v > 0)
            steps += std::fabs(st.end.value) / v / loaded.size.dt;
    }
    r.cost = steps * double(loaded.size.bonds);
    return ok;
}

// A study's variant of a case: loaded, run from the start, timed.
int run_one(const json& doc, const std::string& label, int index, int total,
            const ReproduceOptions& o, ProgressBar& bar, CaseRun& v) {
    if (const int rc = load_run(doc, label, label, v); rc != ok) return rc;
    ReproduceObserver obs(bar, index, total, label);
    const auto t0 = std::chrono::steady_clock::now();
    Simulation sim(v.c, RunOptions{o.threads, 0.5});
    v.summary = sim.run(obs);
    bar.finish();
    v.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!report_run(v, 28, obs)) return run_failed;
    v.curve = sim.curve();
    v.final_state = sim.state();
    return ok;
}

int mixity_of(const CaseRun& r, const std::string& label, const ReproduceOptions& o,
              ProgressBar& bar, Mixity& out) {
    out.measured = false;
    const Peak p = peak_of(r.curve, observable_index(r.c, "apex_Fy"), -1);
    json doc = r.document;
    auto& end = doc["stages"][0]["end"];
    if (end.value("type", "") != "displacement") return ok;
    end["value"] = 0.4 * p.displacement_m;
    CaseRun v;
    if (const int rc = run_one(doc, label, 0, 1, o, bar, v); rc != ok) return rc;
    const double a = r.c.geometry.notch_length, h = r.c.discretization.spacing;
    out.m = notch_tip_mixity(v.final_state, a, h, 3 * h);
    out.kink_deg = std::fabs(mts_kink_angle_deg(out.m.ratio()));
    out.apex_mm = std::fabs(0.4 * p.displacement_m) * 1e3;
    out.broken = v.summary.broken_bonds;
    out.measured = true;
    return ok;
}

// Runs some of a variant's cases in order: a bending case (then its mixity run), or
// the tearing cases of one Delta_y, whose pre-bend stage is the same problem and
// runs once.
int run_group(Variant& v, const std::vector<std::size_t>& indices, const ReproduceOptions& o,
              ProgressBar& bar) {
    std::map<char, Checkpoint> prebend;
    for (const std::size_t k : indices) {
        auto& r = v.runs[k];
        const auto t0 = std::chrono::steady_clock::now();
        const std::string label = v.suffix.empty() ? r.name : r.name + " " + v.name;
        ReproduceObserver obs(bar, int(k), int(v.runs.size()), label);
        const bool tearing = r.name.rfind("tear-", 0) == 0 && r.c.stages.size() == 2;
        const char dy = r.name.back();
        std::unique_ptr<Simulation> sim;
        if (tearing && prebend.count(dy)) {
            sim = std::make_unique<Simulation>(r.c, RunOptions{o.threads, 0.5}, prebend.at(dy));
            r.summary = sim->run(obs);
        } else if (tearing) {
            RunOptions first{o.threads, 0.5};
            first.stop_after_stage = 0;
            Simulation bend(r.c, first);
            const RunSummary s1 = bend.run(obs);
            if (s1.status != RunSummary::Status::succeeded) {
                r.summary = s1;
            } else {
                prebend[dy] = bend.checkpoint();
                sim = std::make_unique<Simulation>(r.c, RunOptions{o.threads, 0.5}, prebend.at(dy));
                r.summary = sim->run(obs);
            }
        } else {
            sim = std::make_unique<Simulation>(r.c, RunOptions{o.threads, 0.5});
            r.summary = sim->run(obs);
        }
        if (sim) {
            r.curve = sim->curve();
            r.final_state = sim->state();
        }
        r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        bar.finish();
        CaseRun shown = r;
        shown.name = label;
        if (!report_run(shown, 24, obs)) return run_failed;
        write_curve(v.curves / (r.name + ".csv"), r);
        write_damage_vtu(v.damage / (r.name + v.suffix + "-final.vtu"), r.final_state);
        write_damage_xy(v.damage / (r.name + v.suffix + "-final.xyd"), r.final_state);
        std::ofstream(v.curves / (r.name + ".summary.json")) << r.summary.to_json().dump(2) << '\n';
        if (v.mixity.count(r.name))
            if (const int rc = mixity_of(r, label + " at 40% of peak", o, bar, v.mixity.at(r.name));
                rc != ok)
                return rc;
    }
    return ok;
}

// One run of the mixed-mode sweep and its mixity.
int run_sweep(Variant& v, SweepRun& s, const ReproduceOptions& o, ProgressBar& bar) {
    json doc = v.find("scb-mixed")->document;
    doc["regions"]["left_support"]["point"][0] = s.x_mm * 1e-3;
    const std::string label = "scb-mixed " + v.name + " x=" + num(s.x_mm, 3);
    if (const int rc = run_one(doc, label, 0, 1, o, bar, s.run); rc != ok) return rc;
    write_curve(v.curves / ("scb-mixed-x" + num(s.x_mm, 3) + ".csv"), s.run);
    return mixity_of(s.run, label + " at 40% of peak", o, bar, s.mixity);
}

// The literal variant's time step: scb-mode1 over its first `travel` of apex
// displacement at the study's dt and at the stable step the variant uses; the
// largest difference of the apex force at the same displacement, over the
// largest force.
int dt_check(Variant& v, double travel, const ReproduceOptions& o, ProgressBar& bar) {
    const CaseRun* base = v.find("scb-mode1");
    CaseRun at[2];
    for (int k = 0; k < 2; ++k) {
        json doc = base->document;
        doc["stages"][0]["end"]["value"] = -travel;
        if (k == 1) doc["solver"]["dt"] = kStudyDt;
        const std::string label =
            std::string("scb-mode1 ") + v.name + (k ? " dt 0.15 us" : " stable dt");
        if (const int rc = run_one(doc, label, 0, 1, o, bar, at[k]); rc != ok) return rc;
    }
    const auto ob = observable_index(at[0].c, "apex_Fy");
    double worst = 0, fmax = 0;
    for (const auto& p : at[0].curve) {
        const double d = std::fabs(p.displacement_m[ob]);
        const double f2 = force_at(at[1].curve, ob, 0, d);
        fmax = std::max(fmax, std::fabs(p.force_N[ob]));
        if (std::isfinite(f2)) worst = std::max(worst, std::fabs(std::fabs(p.force_N[ob]) - f2));
    }
    v.dt_check = {{"case", "scb-mode1"},
                  {"apex_travel_mm", travel * 1e3},
                  {"dt_stable_s", at[0].summary.dt},
                  {"dt_study_s", at[1].summary.dt},
                  {"steps_stable", at[0].summary.steps},
                  {"steps_study", at[1].summary.steps},
                  {"wall_s_stable", at[0].wall_s},
                  {"wall_s_study", at[1].wall_s},
                  {"max_force_N", fmax},
                  {"max_difference_N", worst},
                  {"max_difference_rel", fmax > 0 ? worst / fmax : 0.0}};
    return ok;
}

// Runs tasks on `jobs` workers (each simulation on o.threads threads); the first failure
// stops the tasks not yet started and is returned.
int run_tasks(std::vector<std::function<int(ProgressBar&)>>& tasks, int jobs) {
    std::atomic<std::size_t> next{0};
    std::atomic<int> failed{ok};
    auto worker = [&] {
        ProgressBar bar(stderr, jobs > 1);
        for (std::size_t k; failed == ok && (k = next++) < tasks.size();)
            if (const int rc = tasks[k](bar); rc != ok) failed = rc;
    };
    std::vector<std::thread> pool;
    for (int w = 1; w < jobs; ++w) pool.emplace_back(worker);
    worker();
    for (auto& t : pool) t.join();
    return failed;
}

// Bending, Table 1, through-thickness tearing of one variant: tables written as
// table1<suffix>.csv, tear-z<suffix>.csv, validation<suffix>.json.
int analyse(Variant& var, const fs::path& out) {
    json& validation = var.validation;
    const Case& any = var.runs.front().c;
    const double h = any.discretization.spacing, delta = any.discretization.horizon;
    const double E = any.material.E, s0 = critical_stretch(any), cmicro = micromodulus(any);
    const double G0 = pmb::energy_release_rate(cmicro, s0, delta);
    const double R = any.geometry.radius, t = any.geometry.thickness, a = any.geometry.notch_length;

    std::ostringstream bending_md, mixity_md;
    for (const std::string name : {"scb-mode1", "scb-mixed"}) {
        CaseRun* r = var.find(name);
        if (!r) continue;
        const auto ob = observable_index(r->c, "apex_Fy");
        const Peak p = peak_of(r->curve, ob, -1);
        const CrackPath path = trace_crack(r->final_state, a, h, 0.25, 6 * h);
        const std::string key = name == "scb-mode1" ? "mode1" : "mixed";
        validation[key]["peak_N"] = std::fabs(p.force_N);
        validation[key]["displacement_at_peak_mm"] = std::fabs(p.displacement_m) * 1e3;
        validation[key]["crack_angle_deg"] = path.angle_at_start_deg;
        validation[key]["crack_top_y_mm"] = path.top_y_m * 1e3;
        validation[key]["crack_max_abs_x_mm"] = path.max_abs_x_m * 1e3;
        json pts = json::array();
        for (const auto& q : path.points) pts.push_back({q.x_m * 1e3, q.y_m * 1e3});
        validation[key]["crack_path_mm"] = pts;
        std::ofstream cp(var.curves / (name + "-crack-path.csv"));
        cp << "x_mm,y_mm,particles\n";
        for (const auto& q : path.points)
            cp << q.x_m * 1e3 << ',' << q.y_m * 1e3 << ',' << q.particles << '\n';
        bending_md << "| " << name << " | " << fixed(std::fabs(p.force_N), 0) << " | "
                   << fixed(std::fabs(p.displacement_m) * 1e3, 3) << " | "
                   << fixed(path.angle_at_start_deg, 1) << " | " << fixed(path.top_y_m * 1e3, 1)
                   << " | " << fixed(path.max_abs_x_m * 1e3, 1) << " |\n";
    }
    for (const std::string name : {"scb-mode1", "scb-mixed"}) {
        CaseRun* r = var.find(name);
        if (!r) continue;
        if (!var.mixity.count(name) || !var.mixity.at(name).measured) continue;
        const Mixity& mx = var.mixity.at(name);
        const std::string key = name == "scb-mode1" ? "mode1" : "mixed";
        validation[key]["notch_sliding_over_opening"] = mx.m.ratio();
        validation[key]["mts_kink_angle_deg"] = mx.kink_deg;
        validation[key]["mixity_broken_bonds"] = mx.broken;
        mixity_md << "| " << name << " | " << fixed(mx.apex_mm, 3) << " | "
                  << num(mx.m.opening_m * 1e6, 3) << " | " << num(mx.m.sliding_m * 1e6, 3) << " | "
                  << fixed(mx.m.ratio(), 2) << " | " << fixed(mx.kink_deg, 1) << " | "
                  << fixed(validation[key]["crack_angle_deg"].get<double>(), 1) << " | "
                  << mx.broken << " |\n";
    }
    var.bending_md = bending_md.str();
    var.mixity_md = mixity_md.str();
    // LEFM: K_Ic = Y P sqrt(pi a) / (2 R t), K_Ic = sqrt(E G0), Y = 6.1 for a/R = 0.5, S/R = 0.75.
    const double Y = 6.1;
    const double K_Ic = std::sqrt(E * G0);
    const double P_lefm = K_Ic * 2 * R * t / (Y * std::sqrt(std::numbers::pi * a));
    validation["mode1"]["lefm_peak_N"] = P_lefm;
    validation["model"] = {{"G0_J_m2", G0},          {"K_Ic_Pa_sqrt_m", K_Ic},
                           {"critical_stretch", s0}, {"micromodulus", cmicro},
                           {"horizon_m", delta},     {"spacing_m", h}};

    // Table 1: in-plane tearing.
    std::ofstream t1csv(out / ("table1" + var.suffix + ".csv"));
    t1csv.precision(10);
    t1csv << "delta_y_mm,delta_x_stage1_mm,delta_x_at_max_mm,max_fx_N,study_delta_x_stage1_mm,"
             "study_delta_x_at_max_mm,study_max_fx_N,rel_diff\n";
    std::ostringstream t1md;
    t1md << "| Delta_y (mm) | Delta_x stage 1 (mm) | study | total Delta_x at max F_x (mm) | study "
            "| max F_x (N) | study | rel. diff |\n"
         << "|---|---|---|---|---|---|---|---|\n";
    for (const auto& row : study_table1) {
        CaseRun* r = var.find("tear-x-dy" + std::to_string(row.dy_mm));
        if (!r) continue;
        const TearXRow tx = tear_x_row(r->c, r->curve, observable_index(r->c, "right_support_Fx"));
        const double dx1 = tx.dx_stage1_m;
        const Peak& p = tx.peak;
        const double rel = (std::fabs(p.force_N) - row.max_fx_N) / row.max_fx_N;
        var.max_fx.push_back(std::fabs(p.force_N));
        validation["tear-x-dy" + std::to_string(row.dy_mm)] = {
            {"max_fx_N", std::fabs(p.force_N)},
            {"delta_x_at_max_mm", p.displacement_m * 1e3},
            {"delta_x_stage1_mm", dx1 * 1e3}};
        t1csv << row.dy_mm << ',' << dx1 * 1e3 << ',' << p.displacement_m * 1e3 << ','
              << std::fabs(p.force_N) << ',' << row.dx_stage1_mm << ',' << row.dx_at_max_mm << ','
              << row.max_fx_N << ',' << rel << '\n';
        t1md << "| " << row.dy_mm << " | " << fixed(dx1 * 1e3, 2) << " | "
             << fixed(row.dx_stage1_mm, 2) << " | " << fixed(p.displacement_m * 1e3, 2) << " | "
             << fixed(row.dx_at_max_mm, 2) << " | " << fixed(std::fabs(p.force_N), 0) << " | "
             << row.max_fx_N << " | " << fixed(100 * rel, 1) << "% |\n";
    }
    var.t1md = t1md.str();
    std::ofstream(out / ("table1" + var.suffix + ".md")) << var.t1md;

    // Through-thickness tearing.
    std::ofstream tz(out / ("tear-z" + var.suffix + ".csv"));
    tz.precision(10);
    tz << "delta_y_mm,confined,max_fz_N,delta_z_at_max_mm,fz_at_20mm_N,no_crack_until_dz_mm,"
          "separation_dz_mm,separated\n";
    std::ostringstream tzmd;
    tzmd << "| case | Delta_y (mm) | confined | max F_z (N) | Delta_z at max (mm) | F_z at Delta_z "
            "= 20 mm (N) | no crack until Delta_z (mm) | complete separation at Delta_z (mm) |\n"
         << "|---|---|---|---|---|---|---|---|\n";
    for (const std::string& name : tear_z_cases) {
        CaseRun* r = var.find(name);
        if (!r) continue;
        const bool confined = name == "tear-z-confined";
        const int dy = confined ? 0 : name.back() - '0';
        const TearZRow zr = tear_z_row(*r);
        var.tear_z[name] = zr;
        const Peak& p = zr.peak;
        tz << dy << ',' << (confined ? 1 : 0) << ',' << std::fabs(p.force_N) << ','
           << std::fabs(p.displacement_m) * 1e3 << ',' << zr.fz_at_20mm_N << ','
           << zr.no_crack_until_m * 1e3 << ',' << zr.separation_m * 1e3 << ','
           << (zr.separated ? 1 : 0) << '\n';
        tzmd << "| " << name << " | " << dy << " | " << (confined ? "yes" : "no") << " | "
             << fixed(std::fabs(p.force_N), 0) << " | "
             << fixed(std::fabs(p.displacement_m) * 1e3, 2) << " | " << fixed(zr.fz_at_20mm_N, 1)
             << " | " << fixed(zr.no_crack_until_m * 1e3, 2) << " | "
             << (zr.separated ? fixed(zr.separation_m * 1e3, 2)
                              : "none by " + fixed(zr.separation_m * 1e3, 0) + " (the run's end)")
             << " |\n";
        validation[name] = {{"max_fz_N", std::fabs(p.force_N)},
                            {"delta_z_at_max_mm", std::fabs(p.displacement_m) * 1e3},
                            {"fz_at_20mm_N", std::isfinite(zr.fz_at_20mm_N) ? json(zr.fz_at_20mm_N)
                                                                            : json(nullptr)},
                            {"no_crack_until_dz_mm", zr.no_crack_until_m * 1e3},
                            {"separation_dz_mm", zr.separation_m * 1e3},
                            {"separated", zr.separated}};
    }
    for (const auto& [name, zr] : var.tear_z)
        if (!zr.separated)
            tzmd << "\n- " << name
                 << ": the supports are still joined by intact bonds at Delta_z = "
                 << fixed(zr.separation_m * 1e3, 0)
                 << " mm, where the run stops; the table gives that end.";
    tzmd << "\n";
    var.tzmd = tzmd.str();
    std::ofstream(out / ("tear-z" + var.suffix + ".md")) << var.tzmd;
    return ok;
}

// The mixed-mode sweep's table: scb-mixed with its left support at each of
// sweep_left_support_mm, for every variant that ran scb-mixed. The case's own
// position (-15 mm) is the variant's scb-mixed run itself.
void mixed_sweep(std::vector<Variant>& variants, const fs::path& out, std::string& md) {
    std::ostringstream table;
    table << "| variant | left support x (mm) | peak (N) | sliding / opening | MTS kink angle "
             "(deg) | crack angle "
             "(deg from +y) | crack reaches y (mm) |\n|---|---|---|---|---|---|---|\n";
    std::map<std::string, double> largest;  // variant -> largest |crack angle|
    std::ostringstream csv;
    csv.precision(10);
    for (auto& var : variants) {
        CaseRun* base = var.find("scb-mixed");
        if (!base || var.sweep.empty()) continue;
        const double h = base->c.discretization.spacing, a = base->c.geometry.notch_length;
        largest[var.name] = 0;
        for (const auto& s : var.sweep) {
            const bool own = s.run.name.empty();
            const CaseRun& r = own ? *base : s.run;
            const Mixity& mx = own ? var.mixity.at("scb-mixed") : s.mixity;
            const Peak p = peak_of(r.curve, observable_index(r.c, "apex_Fy"), -1);
            const CrackPath path = trace_crack(r.final_state, a, h, 0.25, 6 * h);
            const double ratio = mx.measured ? mx.m.ratio() : std::nan(""),
                         kink = mx.measured ? mx.kink_deg : std::nan("");
            largest[var.name] = std::max(largest[var.name], std::fabs(path.angle_at_start_deg));
            csv << var.name << ',' << s.x_mm << ',' << std::fabs(p.force_N) << ',' << ratio << ','
                << kink << ',' << path.angle_at_start_deg << '\n';
            table << "| " << var.name << " | " << num(s.x_mm, 3) << " | "
                  << fixed(std::fabs(p.force_N), 0) << " | " << fixed(ratio, 2) << " | "
                  << fixed(kink, 1) << " | " << fixed(path.angle_at_start_deg, 1) << " | "
                  << fixed(path.top_y_m * 1e3, 1) << " |\n";
        }
    }
    if (largest.empty()) return;
    std::ofstream(out / "mixed-sweep.csv") << "variant,left_support_x_mm,peak_N,sliding_over_"
                                              "opening,mts_kink_angle_deg,crack_angle_deg\n"
                                           << csv.str();
    table << "\n";
    for (const auto& [name, angle] : largest)
        table << "- " << name << ": the largest crack angle over the sweep is " << fixed(angle, 1)
              << " degrees: "
              << (angle >= 10 ? "the crack turns by 10 degrees or more at some position."
                              : "no support position turns the crack by 10 degrees or more.")
              << "\n";
    md = table.str();
}

// One row of the comparison with the study: what the variant shows and whether it
// holds; empty `shown` when the variant did not run the cases it needs.
struct Verdict {
    std::string shown;
    bool holds = false;
    std::string note;
};

// Each qualitative conclusion of the study, checked against each variant's numbers.
std::string comparison_with_study(const std::vector<Variant>& variants) {
    using Check = std::function<Verdict(const Variant&)>;
    auto number = [](const json& v, const std::string& a, const std::string& b) {
        return v.contains(a) && v[a].contains(b) && v[a][b].is_number() ? v[a][b].get<double>()
                                                                        : std::nan("");
    };
    const std::vector<std::pair<std::string, Check>> checks = {
        {"pre-bending lowers in-plane tearing strength, about 17% at Delta_y = 3 mm",
         [](const Variant& v) {
             Verdict r;
             if (v.max_fx.size() != 4) return r;
             bool falls = true;
             for (int k = 1; k < 4; ++k) falls &= v.max_fx[k] < v.max_fx[k - 1];
             const double drop = 100 * (v.max_fx[3] - v.max_fx[0]) / v.max_fx[0];
             r.shown = "max F_x " + fixed(v.max_fx[0], 0) + " -> " + fixed(v.max_fx[3], 0) +
                       " N (" + fixed(drop, 1) + "%)";
             r.holds = falls;
             if (falls && std::fabs(drop + 16.7) > 8)
                 r.note = drop < -16.7 ? ", but the drop is larger" : ", but the drop is smaller";
             return r;
         }},
        {"pre-bending raises the through-thickness tearing resistance (F_z at Delta_z = 20 mm)",
         [&](const Variant& v) {
             Verdict r;
             const double a = number(v.validation, "tear-z-dy0", "fz_at_20mm_N"),
                          b = number(v.validation, "tear-z-dy3", "fz_at_20mm_N");
             if (!v.validation.contains("tear-z-dy0") || !v.validation.contains("tear-z-dy3"))
                 return r;
             r.shown = fixed(a, 1) + " N (Delta_y = 0) -> " + fixed(b, 1) + " N (Delta_y = 3 mm)";
             r.holds = b > a;
             return r;
         }},
        {"confinement (u_x = 0) lowers the through-thickness tearing strength",
         [&](const Variant& v) {
             Verdict r;
             const double a = number(v.validation, "tear-z-dy0", "max_fz_N"),
                          b = number(v.validation, "tear-z-confined", "max_fz_N");
             if (!std::isfinite(a) || !std::isfinite(b)) return r;
             r.shown = "max F_z " + fixed(a, 0) + " N unconfined, " + fixed(b, 0) + " N confined";
             r.holds = b < a;
             return r;
         }},
        {"confinement speeds the through-thickness crack (separation at a smaller Delta_z)",
         [&](const Variant& v) {
             Verdict r;
             const auto a = v.tear_z.find("tear-z-dy0"), b = v.tear_z.find("tear-z-confined");
             if (a == v.tear_z.end() || b == v.tear_z.end()) return r;
             auto text = [](const TearZRow& z) {
                 return z.separated ? fixed(z.separation_m * 1e3, 1) + " mm"
                                    : "none by " + fixed(z.separation_m * 1e3, 0) + " mm";
             };
             r.shown =
                 "separation " + text(a->second) + " unconfined, " + text(b->second) + " confined";
             r.holds = b->second.separated &&
                       (!a->second.separated || b->second.separation_m < a->second.separation_m);
             return r;
         }},
        {"the mixed-mode crack leaves the notch tip at an angle (10 degrees or more)",
         [&](const Variant& v) {
             Verdict r;
             const double angle = number(v.validation, "mixed", "crack_angle_deg");
             if (!std::isfinite(angle)) return r;
             r.shown = fixed(angle, 1) + " deg";
             r.holds = std::fabs(angle) >= 10;
             return r;
         }},
        {"the mode-I crack runs straight from the notch tip to the apex",
         [&](const Variant& v) {
             Verdict r;
             const double top = number(v.validation, "mode1", "crack_top_y_mm"),
                          x = number(v.validation, "mode1", "crack_max_abs_x_mm");
             if (!std::isfinite(top)) return r;
             r.shown = "reaches y = " + fixed(top, 1) + " mm, max |x| " + fixed(x, 1) + " mm";
             r.holds = top > 65 && x < 8;
             return r;
         }},
    };
    std::ostringstream md;
    md << "## Comparison with the study\n\nEach verdict is computed from the numbers beside "
          "it.\n\n| the study's "
          "conclusion |";
    for (const auto& v : variants) md << ' ' << v.name << " | verdict |";
    md << "\n|---|";
    for (std::size_t k = 0; k < variants.size(); ++k) md << "---|---|";
    md << "\n";
    for (const auto& [conclusion, check] : checks) {
        std::ostringstream row;
        bool any = false;
        for (const auto& v : variants) {
            const Verdict r = check(v);
            any |= !r.shown.empty();
            row << ' ' << (r.shown.empty() ? "not run" : r.shown) << " | "
                << (r.shown.empty() ? ""
                    : r.holds       ? "reproduced" + r.note
                                    : "**not reproduced**")
                << " |";
        }
        if (any) md << "| " << conclusion << " |" << row.str() << "\n";
    }
    md << "\n";
    return md.str();
}

// What the runs in this report show about where the model and the study part:
// only statements backed by a number printed here.
std::string likely_reasons(const std::vector<Variant>& variants, const std::string& rate_summary,
                           const std::string& thickness_summary, const std::string& sweep_md) {
    std::ostringstream md;
    md << "Where the model and the study part, as far as the runs in this report show (nothing is "
          "tuned; every case "
          "of a variant uses the same parameters):\n\n";
    const Variant& main = variants.front();
    const json& v = main.validation;
    if (v.contains("mode1") && v["mode1"].contains("displacement_at_peak_mm") &&
        main.max_fx.size() == 4) {
        const double dpeak = v["mode1"]["displacement_at_peak_mm"];
        md << "- **Pre-bending cracks the specimen.** The mode-I peak comes at " << fixed(dpeak, 2)
           << " mm of apex travel in the main run"
           << (dpeak < 3 ? ", below the pre-bend of Delta_y = 3 mm" : "") << "; max F_x changes by "
           << fixed(100 * (main.max_fx[3] - main.max_fx[0]) / main.max_fx[0], 1)
           << "% from Delta_y = 0 to 3 mm (study -16.7%).\n";
    }
    if (main.max_fx.size() == 4) {
        const double dx = v.contains("tear-x-dy0")
                              ? v["tear-x-dy0"]["delta_x_at_max_mm"].get<double>()
                              : std::nan("");
        md << "- **Rate.** The main runs reach max F_x at Delta_x = " << fixed(dx, 2)
           << " mm (Delta_y = 0; study 3.36 mm) at rate scale "
           << num(main.runs.front().c.solver.rate_scale, 4) << ".";
        for (const auto& var : variants) {
            if (&var == &main || var.max_fx.size() != 4) continue;
            md << " The " << var.name << " variant (rate scale "
               << num(var.runs.front().c.solver.rate_scale, 4) << "): max F_x "
               << fixed(var.max_fx[0], 0) << " N at Delta_x = "
               << fixed(var.validation["tear-x-dy0"]["delta_x_at_max_mm"].get<double>(), 2)
               << " mm (study 827 N at 3.36 mm).";
        }
        md << (rate_summary.empty() ? "" : " The loading-rate study above: " + rate_summary)
           << "\n";
    }
    const auto z0 = main.tear_z.find("tear-z-dy0");
    if (z0 != main.tear_z.end()) {
        md << "- **Thickness.** With the main runs' bonded layers the first bond of the z tearing "
              "stage breaks at Delta_z = "
           << fixed(z0->second.no_crack_until_m * 1e3, 2) << " mm (tear-z-dy0)";
        for (const auto& var : variants) {
            if (&var == &main) continue;
            const auto z = var.tear_z.find("tear-z-dy0");
            if (z == var.tear_z.end()) continue;
            md << "; with the " << var.name << " variant's unbonded layers at "
               << fixed(z->second.no_crack_until_m * 1e3, 2) << " mm, and the supports separate "
               << (z->second.separated
                       ? "at " + fixed(z->second.separation_m * 1e3, 1) + " mm"
                       : "not by " + fixed(z->second.separation_m * 1e3, 0) + " mm");
        }
        md << "."
           << (thickness_summary.empty() ? "" : " The thickness study above: " + thickness_summary)
           << "\n";
    }
    if (!sweep_md.empty())
        md << "- **Shear in a bond-based model.** PMB bonds fail by stretch alone. The mixed-mode "
              "sweep above gives the "
              "crack angle beside the angle the maximum tangential stress criterion expects from "
              "the measured "
              "sliding / opening at each support position.\n";
    md << "\n";
    return md.str();
}

}  // namespace

int reproduce_command(const ReproduceOptions& o) {
    const fs::path out(o.out_dir);
    std::error_code ec;
    fs::create_directories(out / "curves", ec);
    fs::create_directories(out / "damage", ec);
    for (const auto& name : o.variants) {
        fs::create_directories(out / "curves" / name, ec);
        fs::create_directories(out / "damage" / name, ec);
    }
    if (ec) {
        std::fprintf(stderr, "cannot create %s: %s\n", o.out_dir.c_str(), ec.message().c_str());
        return io_error;
    }
    const std::vector<std::string> names = {
        "scb-mode1",  "scb-mixed",  "tear-x-dy0", "tear-x-dy1", "tear-x-dy2",     "tear-x-dy3",
        "tear-z-dy0", "tear-z-dy1", "tear-z-dy2", "tear-z-dy3", "tear-z-confined"};
    const double factor = o.quick ? 2.0 : 1.0;

    std::vector<Variant> variants(1);
    variants[0].name = "main";
    variants[0].curves = out / "curves";
    variants[0].damage = out / "damage";
    for (const auto& name : o.variants) {
        if (std::any_of(variants.begin(), variants.end(),
                        [&](const Variant& v) { return v.name == name; }))
            continue;
        Variant v;
        v.name = name;
        v.suffix = "-" + name;
        v.curves = out / "curves" / name;
        v.damage = out / "damage" / name;
        variants.push_back(std::move(v));
    }

    // Load and transform every case first, so a bad file stops the run before any work.
    for (const auto& name : names) {
        if (!o.only.empty() && std::find(o.only.begin(), o.only.end(), name) == o.only.end())
            continue;
        const fs::path file = fs::path(o.cases_dir) / (name + ".json");
        std::ifstream in(file);
        if (!in) {
            std::fprintf(stderr, "cannot open %s\n", file.c_str());
            return io_error;
        }
        json doc = json::parse(in, nullptr, false);
        if (doc.is_discarded()) {
            std::fprintf(stderr, "%s: not valid JSON\n", file.c_str());
            return invalid_case;
        }
        if (factor != 1.0) doc = coarsen(doc, factor);
        if (o.rate_scale > 0) {
            doc["solver"]["rate_scale"] = o.rate_scale;
            doc["solver"].erase("dt");
        }
        if (o.auto_dt) doc["solver"].erase("dt");
        doc["outputs"]["snapshot_every"] = 0;
        for (auto& var : variants) {
            if (!var.suffix.empty() && !o.variant_only.empty() &&
                std::find(o.variant_only.begin(), o.variant_only.end(), name) ==
                    o.variant_only.end())
                continue;
            const json vdoc = var.name == "literal" ? literal_document(doc) : doc;
            CaseRun r;
            if (const int rc =
                    load_run(vdoc, name,
                             file.string() + (var.suffix.empty() ? "" : " (" + var.name + ")"), r);
                rc != ok)
                return rc;
            var.runs.push_back(std::move(r));
        }
    }
    if (variants.front().runs.empty()) {
        std::fprintf(stderr, "no case selected\n");
        return invalid_case;
    }
    variants.erase(std::remove_if(variants.begin() + 1, variants.end(),
                                  [](const Variant& v) { return v.runs.empty(); }),
                   variants.end());

    // Every run of every variant as tasks, the longest first, on o.jobs workers: a bending
    // case and its mixity run, the tearing cases of one Delta_y, a sweep position.
    const auto t_all = std::chrono::steady_clock::now();
    std::vector<std::pair<double, std::function<int(ProgressBar&)>>> planned;
    for (auto& var : variants) {
        std::map<std::string, std::vector<std::size_t>> groups;
        std::map<std::string, double> cost;
        for (std::size_t k = 0; k < var.runs.size(); ++k) {
            const auto& r = var.runs[k];
            const bool tearing = r.name.rfind("tear-", 0) == 0;
            // Only the tearing cases that share a pre-bend stage share a task.
            const std::string group =
                tearing && r.c.stages.size() == 2 ? std::string("tear-dy") + r.name.back() : r.name;
            groups[group].push_back(k);
            cost[group] += r.cost;
            if (!tearing) var.mixity[r.name] = {};
        }
        for (auto& [group, indices] : groups)
            planned.push_back({cost[group], [&var, indices, &o](ProgressBar& bar) {
                                   return run_group(var, indices, o, bar);
                               }});
        if (CaseRun* mixed = var.find("scb-mixed")) {
            const double own_x = mixed->c.regions.at("left_support").a[0] * 1e3;
            var.sweep.resize(std::size(sweep_left_support_mm));
            for (std::size_t k = 0; k < var.sweep.size(); ++k) {
                var.sweep[k].x_mm = sweep_left_support_mm[k];
                if (std::fabs(var.sweep[k].x_mm - own_x) < 1e-9) continue;
                SweepRun* s = &var.sweep[k];
                planned.push_back({mixed->cost, [&var, s, &o](ProgressBar& bar) {
                                       return run_sweep(var, *s, o, bar);
                                   }});
            }
        }
        if (var.name == "literal" && !o.quick && var.find("scb-mode1"))
            planned.push_back({var.find("scb-mode1")->cost, [&var, &o](ProgressBar& bar) {
                                   return dt_check(var, 0.00025, o, bar);
                               }});
    }
    std::stable_sort(planned.begin(), planned.end(),
                     [](const auto& a, const auto& b) { return a.first > b.first; });
    std::vector<std::function<int(ProgressBar&)>> tasks;
    for (auto& p : planned) tasks.push_back(std::move(p.second));
    if (const int rc = run_tasks(tasks, std::max(1, o.jobs)); rc != ok) return rc;
    for (auto& var : variants)
        if (const int rc = analyse(var, out); rc != ok) return rc;
    ProgressBar bar(stderr, false);
    Variant& mainv = variants.front();
    auto find = [&](const std::string& name) { return mainv.find(name); };
    const Case* any = &mainv.runs.front().c;
    const double h = any->discretization.spacing, delta = any->discretization.horizon;
    const double E = any->material.E;
    const double s0 = critical_stretch(*any), cmicro = micromodulus(*any);
    const double G0 = pmb::energy_release_rate(cmicro, s0, delta);
    const double t = any->geometry.thickness;
    const double P_lefm = mainv.validation["mode1"]["lefm_peak_N"];
    const double K_Ic = std::sqrt(E * G0);
    json& validation = mainv.validation;
    for (auto& var : variants)
        if (!var.dt_check.is_null()) var.validation["dt_check"] = var.dt_check;
    const double runs_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_all).count();

    // The mixed-mode sweep.
    std::string sweep_md;
    mixed_sweep(variants, out, sweep_md);

    // Loading-rate study: the same tearing cases, every stage at one higher rate.
    std::ostringstream ratemd;
    std::string rate_summary;
    if (!o.rate_study.empty()) {
        std::ofstream rcsv(out / "rate-study.csv");
        rcsv.precision(10);
        rcsv << "rate_scale,delta_y_mm,delta_x_stage1_mm,delta_x_at_max_mm,max_fx_N,study_delta_x_"
                "at_max_mm,"
                "study_max_fx_N,rel_diff,fx_first_point_N,steps,wall_s\n";
        ratemd << "| rate scale | tearing rate (mm/min) | Delta_y (mm) | Delta_x stage 1 (mm) | "
                  "study | Delta_x at max F_x (mm) "
                  "| study | max F_x (N) | study | rel. diff | F_x at the tearing stage's first "
                  "point (N) "
                  "|\n|---|---|---|---|---|---|---|---|---|---|---|\n";
        std::map<double, std::vector<double>> fx_at, dx_at;  // per scale, per Delta_y
        std::vector<double> scales{mainv.runs.front().c.solver.rate_scale};
        scales.insert(scales.end(), o.rate_study.begin(), o.rate_study.end());
        for (std::size_t si = 0; si < scales.size(); ++si) {
            const double scale = scales[si];
            for (const auto& row : study_table1) {
                CaseRun* base = find("tear-x-dy" + std::to_string(row.dy_mm));
                if (!base) continue;
                const CaseRun* r = base;  // the main run, or this scale's variant of it
                CaseRun v;
                if (si > 0) {
                    json doc = base->document;
                    doc["solver"]["rate_scale"] = scale;
                    doc["solver"].erase("dt");
                    // The same curve resolution in displacement: fewer steps per point at a higher
                    // rate.
                    const double every =
                        doc["outputs"].value("curve_every", 1) * scales.front() / scale;
                    doc["outputs"]["curve_every"] = std::max<std::int64_t>(1, std::llround(every));
                    const std::string label = base->name + " x" + num(scale, 3);
                    if (const int rc = run_one(doc, label, int(row.dy_mm), 4, o, bar, v); rc != ok)
                        return rc;
                    r = &v;
                    write_curve(out / "curves" / (base->name + "-rate" + num(scale, 3) + ".csv"),
                                v);
                }
                const TearXRow tx =
                    tear_x_row(r->c, r->curve, observable_index(r->c, "right_support_Fx"));
                const double fx = std::fabs(tx.peak.force_N);
                const double rel = (fx - row.max_fx_N) / row.max_fx_N;
                fx_at[scale].push_back(fx);
                dx_at[scale].push_back(tx.peak.displacement_m * 1e3);
                rcsv << scale << ',' << row.dy_mm << ',' << tx.dx_stage1_m * 1e3 << ','
                     << tx.peak.displacement_m * 1e3 << ',' << fx << ',' << row.dx_at_max_mm << ','
                     << row.max_fx_N << ',' << rel << ',' << tx.fx_first_N << ','
                     << r->summary.steps << ',' << r->wall_s << '\n';
                ratemd << "| " << num(scale, 3) << (si == 0 ? " (main runs)" : "") << " | "
                       << num(20 * scale, 3) << " | " << row.dy_mm << " | "
                       << fixed(tx.dx_stage1_m * 1e3, 2) << " | " << fixed(row.dx_stage1_mm, 2)
                       << " | " << fixed(tx.peak.displacement_m * 1e3, 2) << " | "
                       << fixed(row.dx_at_max_mm, 2) << " | " << fixed(fx, 0) << " | "
                       << row.max_fx_N << " | " << fixed(100 * rel, 1) << "% | "
                       << fixed(tx.fx_first_N, 0) << " |\n";
            }
        }
        ratemd
            << "\nThe last column is F_x at the tearing stage's first curve point, one curve "
               "interval after "
               "the supports start to move: mostly the body's inertial reaction to the drive's "
               "sudden velocity. "
               "Where it is a large part of max F_x, the peak is not a quasi-static strength.\n\n";
        std::ostringstream rs;
        for (const double scale : scales) {
            const auto& f = fx_at[scale];
            const auto& x = dx_at[scale];
            if (f.size() != 4) continue;
            ratemd << "- rate scale " << num(scale, 3) << ": max F_x " << fixed(f[0], 0)
                   << " N at Delta_y = 0 (study 827), "
                   << "Delta_x at max " << fixed(x[0], 2)
                   << " mm (study 3.36); pre-bending to 3 mm changes max F_x by "
                   << fixed(100 * (f[3] - f[0]) / f[0], 1) << "% (study -16.7%).\n";
            rs << "rate scale " << num(scale, 3) << ", Delta_x at max " << fixed(x[0], 2)
               << " mm; ";
        }
        rate_summary = rs.str();
    }

    // Thickness study: the through-thickness tearing cases again with a true 3D
    // lattice through the thickness (spacing h in z too) instead of the layers.
    std::ostringstream thickmd;
    std::string thickness_summary;
    if (o.thickness_study) {
        std::ofstream tcsv(out / "thickness-study.csv");
        tcsv.precision(10);
        tcsv << "thickness,delta_y_mm,confined,max_fz_N,delta_z_at_max_mm,fz_at_20mm_N,no_crack_"
                "until_dz_mm,"
                "separation_dz_mm,separated,particles,bonds,steps,wall_s\n";
        thickmd << "| thickness | case | particles | max F_z (N) | Delta_z at max (mm) | F_z at "
                   "Delta_z = 20 mm (N) "
                   "| no crack until Delta_z (mm) | complete separation at Delta_z (mm) "
                   "|\n|---|---|---|---|---|---|---|---|\n";
        const std::vector<std::string>& zn = tear_z_cases;
        std::map<std::string, std::map<std::string, TearZRow>> rows;  // thickness -> case -> row
        for (const std::string thickness : {"layers", "lattice"}) {
            for (std::size_t k = 0; k < zn.size(); ++k) {
                CaseRun* base = find(zn[k]);
                if (!base) continue;
                const CaseRun* r = base;
                CaseRun v;
                if (thickness == "lattice") {
                    json doc = base->document;
                    doc["discretization"]["thickness"] = {{"mode", "lattice"}};
                    if (const int rc =
                            run_one(doc, zn[k] + " lattice", int(k), int(zn.size()), o, bar, v);
                        rc != ok)
                        return rc;
                    write_curve(out / "curves" / (zn[k] + "-lattice.csv"), v);
                    write_damage_vtu(out / "damage" / (zn[k] + "-lattice-final.vtu"),
                                     v.final_state);
                    r = &v;
                }
                const TearZRow zr = tear_z_row(*r);
                rows[thickness][zn[k]] = zr;
                const bool confined = zn[k] == "tear-z-confined";
                tcsv << thickness << ',' << (confined ? 0 : zn[k].back() - '0') << ','
                     << (confined ? 1 : 0) << ',' << std::fabs(zr.peak.force_N) << ','
                     << std::fabs(zr.peak.displacement_m) * 1e3 << ',' << zr.fz_at_20mm_N << ','
                     << zr.no_crack_until_m * 1e3 << ',' << zr.separation_m * 1e3 << ','
                     << (zr.separated ? 1 : 0) << ',' << r->summary.particles << ','
                     << r->summary.bonds << ',' << r->summary.steps << ',' << r->wall_s << '\n';
                thickmd << "| " << thickness << (thickness == "layers" ? " (main runs)" : "")
                        << " | " << zn[k] << " | " << r->summary.particles << " | "
                        << fixed(std::fabs(zr.peak.force_N), 0) << " | "
                        << fixed(std::fabs(zr.peak.displacement_m) * 1e3, 2) << " | "
                        << fixed(zr.fz_at_20mm_N, 1) << " | " << fixed(zr.no_crack_until_m * 1e3, 2)
                        << " | "
                        << (zr.separated ? fixed(zr.separation_m * 1e3, 2)
                                         : "none by " + fixed(zr.separation_m * 1e3, 0))
                        << " |\n";
            }
        }
        thickmd << "\n";
        std::ostringstream ts;
        for (const auto& [thickness, by_case] : rows) {
            if (by_case.count("tear-z-dy0"))
                ts << thickness << ": first broken bond at Delta_z = "
                   << fixed(by_case.at("tear-z-dy0").no_crack_until_m * 1e3, 2)
                   << " mm (tear-z-dy0); ";
            if (by_case.size() != zn.size()) continue;
            bool rises = true;
            for (int dy = 1; dy < 4; ++dy)
                rises = rises && by_case.at("tear-z-dy" + std::to_string(dy)).fz_at_20mm_N >
                                     by_case.at("tear-z-dy" + std::to_string(dy - 1)).fz_at_20mm_N;
            const double unconf = std::fabs(by_case.at("tear-z-dy0").peak.force_N);
            const double conf = std::fabs(by_case.at("tear-z-confined").peak.force_N);
            thickmd << "- " << thickness << ": F_z at Delta_z = 20 mm "
                    << (rises ? "rises" : "does not rise")
                    << " with Delta_y (study: rises); confinement "
                    << (conf < unconf ? "lowers" : "raises") << " max F_z, " << fixed(unconf, 0)
                    << " -> " << fixed(conf, 0) << " N (study: lowers).\n";
        }
        thickness_summary = ts.str();
    }
    for (const auto& var : variants)
        std::ofstream(out / ("validation" + var.suffix + ".json"))
            << var.validation.dump(2) << '\n';

    // Plots.
    if (have_gnuplot()) {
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
        for (const auto& var : variants) {
            const std::string sfx = var.suffix,
                              in = var.suffix.empty() ? "" : " (" + var.name + ")";
            plot("mode1-mixed" + sfx + ".png", "SCB bending: apex force vs apex displacement" + in,
                 "apex displacement -Delta_y (mm)", var.curves,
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
            plot("tear-x" + sfx + ".png",
                 "In-plane tearing: F_x at the right support vs Delta_x" + in, "Delta_x (mm)",
                 var.curves, tx, "right_support_Fx_displacement_m", "right_support_Fx_force_N", 1);
            plot("tear-z" + sfx + ".png", "Through-thickness tearing: F_z vs Delta_z" + in,
                 "Delta_z (mm)", var.curves, tzs, "right_support_Fz_displacement_m",
                 "right_support_Fz_force_N", -1);
        }
        if (!sweep_md.empty()) {
            gp << "set output 'mixed-sweep.png'\nset title 'Mixed mode: crack angle and MTS kink "
                  "angle vs left "
                  "support'\nset xlabel 'left support x (mm)'\nset ylabel 'angle (deg)'\nset key "
                  "top left\nplot ";
            bool first = true;
            for (const auto& var : variants) {
                if (!var.validation.contains("mixed")) continue;
                const std::string sel = "(strcol(1) eq '" + var.name + "' ? column(";
                gp << (first ? "" : ", ") << "'mixed-sweep.csv' using 2:" << sel
                   << "6) : NaN) with linespoints lw 2 pt 7 title 'crack angle, " << var.name
                   << "', 'mixed-sweep.csv' using 2:" << sel
                   << "5) : NaN) with linespoints lw 2 dt 2 pt 6 title 'MTS kink angle, "
                   << var.name << "'";
                first = false;
            }
            gp << "\nset key default\n";
        }
        gp << "set datafile separator whitespace\nunset key\nset size ratio -1\nset palette "
              "defined (0 '#2040a0', 0.5 '#f0e040', 1 '#c01010')\n"
           << "set cbrange [0:1]\nset xlabel 'x (mm)'\nset ylabel 'y (mm)'\n";
        for (const auto& var : variants)
            for (const auto& r : var.runs) {
                const std::string base =
                    fs::relative(var.damage, out).generic_string() + "/" + r.name + var.suffix;
                gp << "set output '" << base << "-final.png'\nset title 'damage, " << r.name << " "
                   << var.name << ", middle layer, final state'\nplot '" << base
                   << "-final.xyd' using 1:2:3 with points pt 7 ps 0.6 lc palette\n";
            }
        run_gnuplot(out, gp.str());
    }
    const double total_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_all).count();

    // The report.
    std::ostringstream report;
    const auto& d = any->discretization;
    report << "# peridyn reproduction of the PVC-foam SCB study\n\n"
           << "Generated by `peridyn reproduce" << (o.quick ? " --quick" : "");
    if (!o.variants.empty()) {
        report << " --variants ";
        for (std::size_t k = 0; k < o.variants.size(); ++k)
            report << (k ? "," : "") << o.variants[k];
    }
    report << "` in " << fixed(total_s, 0) << " s (" << fixed(runs_s, 0)
           << " s of it the study's cases and the "
           << "mixed-mode sweep) with " << std::max(1, o.jobs) << " run(s) side by side on "
           << (mainv.runs.front().summary.threads)
           << " thread(s) each. The model, the specimen, every case and each decision with its "
              "default and reason: "
              "`docs/model.md` in the peridyn repository.\n\n"
           << "## Discretization and decisions\n\n"
           << "- spacing h = " << h * 1e3 << " mm"
           << (o.quick ? " (quick: twice the study's 1.25 mm)" : " (the study's)")
           << ", horizon delta = " << delta * 1e3 << " mm (3 h), "
           << mainv.runs.front().summary.particles << " particles, "
           << mainv.runs.front().summary.bonds << " bonds.\n"
           << "- thickness: " << mainv.runs.front().summary.thickness_treatment << ".\n"
           << "- volume correction: "
           << (d.partial_volume ? "partial (LAMMPS linear rule)" : "none")
           << "; surface correction: " << (d.surface_correction ? "energy method" : "none") << ".\n"
           << "- material: E = " << E / 1e6 << " MPa, rho = " << any->material.density
           << " kg/m^3, s0 = sigma_max/E = " << num(s0, 5)
           << "; micromodulus c = 12E/(pi delta^4) = " << num(cmicro, 5)
           << "; implied G0 = pi c s0^2 delta^5/10 = " << num(G0, 4) << " J/m^2.\n"
           << "- solver: " << mainv.runs.front().summary.integrator << ", rate scale "
           << num(mainv.runs.front().c.solver.rate_scale) << " (bending "
           << num(2.0 * mainv.runs.front().c.solver.rate_scale, 4) << " mm/min, tearing "
           << num(20.0 * mainv.runs.front().c.solver.rate_scale, 4)
           << " mm/min), dt = " << num(mainv.runs.front().summary.dt, 4) << " s (stable bound "
           << num(mainv.runs.front().summary.stable_dt, 4) << " s).\n"
           << "- grips: every particle within " << num(any->regions.at("apex").radius * 1e3, 4)
           << " mm (2.5 spacings) of the loading or support line, through the thickness; "
              "mixed-mode left support at x = -15 mm;\n"
           << "  in-plane tearing moves the supports apart (left -x, right +x), through-thickness "
              "tearing left +z, right -z;\n"
           << "  Delta_x and Delta_z are the right support's mean displacement, F its reaction "
              "force.\n"
           << "- through-thickness tearing runs until the supports are no longer joined by any "
              "chain of intact bonds "
              "(complete separation) or Delta_z = 120 mm, whichever comes first.\n\n"
           << "## Mode I and mixed mode\n\n"
           << "| case | peak force (N) | apex displacement at peak (mm) | crack angle at notch tip "
              "(deg from +y) | crack reaches y (mm) | max |x| of crack line (mm) |\n"
           << "|---|---|---|---|---|---|\n"
           << mainv.bending_md << "\n"
           << "LEFM estimate of the mode-I peak from the model's own G0: K_Ic = sqrt(E G0) = "
           << num(K_Ic, 4) << " Pa m^0.5, P = K_Ic 2 R t / (Y sqrt(pi a)) with Y = 6.1: **"
           << fixed(P_lefm, 0) << " N**";
    if (validation.contains("mode1") && validation["mode1"].contains("peak_N"))
        report << " vs the model's " << fixed(validation["mode1"]["peak_N"].get<double>(), 0)
               << " N ("
               << fixed(100 * (validation["mode1"]["peak_N"].get<double>() - P_lefm) / P_lefm, 1)
               << "%)";
    report << ".\n\n";
    const std::string mixity_header =
        "| case | apex displacement (mm) | opening (um) | sliding (um) | sliding / opening | MTS "
        "kink angle "
        "(deg) | crack angle in this run (deg) | bonds broken by then "
        "|\n|---|---|---|---|---|---|---|---|\n";
    if (!mainv.mixity_md.empty())
        report << "Mode mixity at the notch tip, from the model itself: each bending case rerun to "
                  "40% of its peak's apex displacement, and the mean displacement jump across the "
                  "notch over the "
                  "particle pairs within 3 spacings below its tip (opening [u_x], sliding [u_y]). "
                  "Near a crack tip "
                  "sliding / opening estimates K_II / K_I; the maximum tangential stress criterion "
                  "(Erdogan & Sih) "
                  "turns that into the kink angle LEFM expects.\n\n"
               << mixity_header << mainv.mixity_md << "\n";
    report << "![bending](mode1-mixed.png)\n\n";
    if (!sweep_md.empty())
        report << "### Where the mixed-mode crack turns (support sweep)\n\n"
               << "scb-mixed with its left support at x = -45, -30, -15, -7.5 and -3.75 mm, "
                  "nothing else changed, "
                  "for each variant; mixity measured as above at 40% of each run's peak. Figures: "
                  "`mixed-sweep.csv`.\n\n"
               << sweep_md << "\n![mixed sweep](mixed-sweep.png)\n\n";
    report << "## In-plane tearing (Table 1)\n\n" << mainv.t1md << "\n![tear-x](tear-x.png)\n\n";
    if (mainv.max_fx.size() == 4)
        report << "Pre-bending to Delta_y = 3 mm changes max F_x by "
               << fixed(100 * (mainv.max_fx[3] - mainv.max_fx[0]) / mainv.max_fx[0], 1)
               << "% (study: -16.7%).\n\n";
    if (!o.rate_study.empty())
        report << "### Loading-rate study (labelled as such)\n\n"
               << "The same four in-plane tearing cases, every stage run at one rate scale for all "
                  "cases (the bending stage too), at the main runs' scale and at each scale given "
                  "to `--rate-study`. "
                  "Nothing else changes: this shows how loading rate alone moves the curves "
                  "relative to the "
                  "study's. Curves: `curves/tear-x-dyN-rateS.csv`; figures: `rate-study.csv`.\n\n"
               << ratemd.str() << "\n";
    report << "## Through-thickness tearing\n\n"
           << mainv.tzmd << "\n![tear-z](tear-z.png)\n\n"
           << "Zones from the damage history: no crack until the first bond broken in the tearing "
              "stage; crack "
              "propagation until no chain of intact bonds joins the two supports (checked every 10 "
              "curve points); "
              "complete separation after that.\n\n";
    if (o.thickness_study)
        report << "### Thickness study (labelled as such)\n\n"
               << "The same through-thickness tearing cases with a true 3D lattice through the "
                  "thickness (spacing "
               << num(h * 1e3, 3) << " mm in z as in x and y: " << std::llround(t / h)
               << " particle planes over the 20 mm, every plane bonded to its neighbours within "
                  "the horizon) instead of the main runs' layers. Everything else is unchanged. "
                  "Curves: "
                  "`curves/tear-z-*-lattice.csv`; damage: `damage/tear-z-*-lattice-final.vtu`; "
                  "figures: `thickness-study.csv`.\n\n"
               << thickmd.str() << "\n";
    for (const auto& var : variants) {
        if (var.name != "literal") continue;
        const auto& r0 = var.runs.front();
        report
            << "## The study as written (literal variant)\n\n"
            << "Every case again as the study states it: " << r0.summary.thickness_treatment
            << " (the layers share no bond), no surface correction, no damping (the study's "
               "equation of motion "
               "has none), rate scale "
            << num(r0.c.solver.rate_scale, 4)
            << " for every stage (the study's Fig. 4: 1.29e-6 m at step 500, "
            << "t = 75 us, is 17.2 mm/s), dt = " << num(r0.summary.dt, 4) << " s (stable bound "
            << num(r0.summary.stable_dt, 4) << " s), " << r0.summary.integrator
            << ". Curves: `curves/literal/`; figures: `table1-literal.csv`, `tear-z-literal.csv`, "
               "`validation-literal.json`.\n\n";
        if (!var.dt_check.is_null())
            report << "Time step: the study's 0.15 us is " << fixed(r0.summary.dt / kStudyDt, 1)
                   << " times smaller than the step used, so it would take that many times the "
                      "steps. scb-mode1 "
                      "over its first "
                   << fixed(var.dt_check["apex_travel_mm"].get<double>(), 2)
                   << " mm of apex travel at both steps ("
                   << var.dt_check["steps_stable"].get<std::int64_t>() << " and "
                   << var.dt_check["steps_study"].get<std::int64_t>()
                   << " steps): the apex force differs by at most "
                   << num(var.dt_check["max_difference_N"].get<double>(), 3) << " N, "
                   << fixed(100 * var.dt_check["max_difference_rel"].get<double>(), 3)
                   << "% of its largest value.\n\n";
        report << "### Main, literal and the study side by side\n\n"
               << "| quantity | main | literal | study |\n|---|---|---|---|\n";
        auto side = [&](const std::string& what, const std::string& key, const std::string& field,
                        int dec, const std::string& study) {
            auto val = [&](const json& v) {
                return v.contains(key) && v[key].contains(field) && v[key][field].is_number()
                           ? fixed(v[key][field].get<double>(), dec)
                           : std::string("not run");
            };
            const std::string m = val(mainv.validation), l = val(var.validation);
            if (m != "not run" || l != "not run")
                report << "| " << what << " | " << m << " | " << l << " | " << study << " |\n";
        };
        side("mode-I peak (N)", "mode1", "peak_N", 0, "not given numerically");
        side("mode-I apex displacement at peak (mm)", "mode1", "displacement_at_peak_mm", 3,
             "not given numerically");
        side("mixed-mode crack angle (deg from +y)", "mixed", "crack_angle_deg", 1,
             "leaves at an angle, curves toward the loading point");
        for (const auto& row : study_table1) {
            const std::string key = "tear-x-dy" + std::to_string(row.dy_mm);
            side("Delta_y = " + std::to_string(row.dy_mm) + " mm: Delta_x from stage 1 (mm)", key,
                 "delta_x_stage1_mm", 2, fixed(row.dx_stage1_mm, 2));
            side("Delta_y = " + std::to_string(row.dy_mm) + " mm: total Delta_x at max F_x (mm)",
                 key, "delta_x_at_max_mm", 2, fixed(row.dx_at_max_mm, 2));
            side("Delta_y = " + std::to_string(row.dy_mm) + " mm: max F_x (N)", key, "max_fx_N", 0,
                 std::to_string(int(row.max_fx_N)));
        }
        for (const std::string& name : tear_z_cases) {
            side(name + ": max F_z (N)", name, "max_fz_N", 0, "not given numerically");
            side(name + ": F_z at Delta_z = 20 mm (N)", name, "fz_at_20mm_N", 1,
                 "not given numerically");
            side(name + ": no crack until Delta_z (mm)", name, "no_crack_until_dz_mm", 1,
                 "zone shown, not given numerically");
            side(name + ": separation at Delta_z (mm)", name, "separation_dz_mm", 1,
                 "curves run to several times the thickness");
        }
        report << "\n(The separation rows give the run's end, 120 mm, where the supports never "
                  "separated; the tables "
                  "below say which.)\n\n"
               << "### Literal variant: mode I and mixed mode\n\n"
               << "| case | peak force (N) | apex displacement at peak (mm) | crack angle at notch "
                  "tip "
                  "(deg from +y) | crack reaches y (mm) | max |x| of crack line (mm) "
                  "|\n|---|---|---|---|---|---|\n"
               << var.bending_md << "\n";
        if (!var.mixity_md.empty()) report << mixity_header << var.mixity_md << "\n";
        report << "![bending, literal](mode1-mixed-literal.png)\n\n### Literal variant: in-plane "
                  "tearing\n\n"
               << var.t1md << "\n![tear-x, literal](tear-x-literal.png)\n\n"
               << "### Literal variant: through-thickness tearing\n\n"
               << var.tzmd << "\n![tear-z, literal](tear-z-literal.png)\n\n";
    }
    report << comparison_with_study(variants)
           << likely_reasons(variants, rate_summary, thickness_summary, sweep_md)
           << "## Run log\n\n| variant | case | steps | wall (s) | broken bonds "
              "|\n|---|---|---|---|---|\n";
    for (const auto& var : variants)
        for (const auto& r : var.runs)
            report << "| " << var.name << " | " << r.name << " | " << r.summary.steps << " | "
                   << fixed(r.wall_s, 1) << " | " << r.summary.broken_bonds << " |\n";
    report << "\nCurves: `curves/*.csv`; final damage fields: `damage/*-final.vtu` (ParaView) and "
              "`damage/*-final.png`.\n";
    std::ofstream(out / "report.md") << report.str();
    std::fprintf(stderr, "wrote %s (total %.0f s)\n", (out / "report.md").c_str(), total_s);
    return ok;
}

}  // namespace peridyn::cli
