// peridyn reproduce: runs every study case and writes the tables, curves,
// plots and the report that compare them with the study (model.md).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <numbers>
#include <sstream>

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
    for (const auto& e : errors) std::fprintf(stderr, "%s: %s\n", label.c_str(), e.to_string().c_str());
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
// peak of F_z, F_z at Delta_z = 20 mm, and the zones from the damage history
// (the first bond broken in the tearing stage; complete separation once the
// force stays below 2% of its peak).
struct TearZRow {
    Peak peak;
    double fz_at_20mm_N = 0, first_break_m = 0, separation_m = 0;
};
TearZRow tear_z_row(const Case& c, const std::vector<CurvePoint>& curve) {
    TearZRow row;
    const auto o = observable_index(c, "right_support_Fz");
    const int tear_stage = int(c.stages.size()) - 1;
    row.peak = peak_of(curve, o, tear_stage);
    const Peak& p = row.peak;
    row.fz_at_20mm_N = force_at(curve, o, tear_stage, 0.020);
    std::int64_t broken_at_start = -1;
    double first_break = std::nan(""), separation = std::nan("");
    for (std::size_t k = 0; k < curve.size(); ++k) {
        const auto& q = curve[k];
        if (q.stage_index != tear_stage) continue;
        if (broken_at_start < 0) broken_at_start = k > 0 ? curve[k - 1].broken_bonds : 0;
        if (std::isnan(first_break) && q.broken_bonds > broken_at_start)
            first_break = std::fabs(q.displacement_m[o]);
        if (k > p.index && std::isnan(separation) &&
            std::fabs(q.force_N[o]) < 0.02 * std::fabs(p.force_N))
            separation = std::fabs(q.displacement_m[o]);
        if (!std::isnan(separation) && std::fabs(q.force_N[o]) >= 0.02 * std::fabs(p.force_N))
            separation = std::nan("");
    }
    row.first_break_m = first_break;
    row.separation_m = separation;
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

// Each qualitative conclusion of the study, checked against this run's numbers.
std::string comparison_with_study(const json& v, const std::vector<double>& max_fx,
                                  bool thickness_study, bool rate_study) {
    std::ostringstream md;
    auto verdict = [](bool holds) { return holds ? "reproduced" : "**not reproduced**"; };
    md << "## Comparison with the study\n\n| the study's conclusion | this run | verdict "
          "|\n|---|---|---|\n";
    if (max_fx.size() == 4) {
        bool falls = true;
        for (int k = 1; k < 4; ++k) falls &= max_fx[k] < max_fx[k - 1];
        const double drop = 100 * (max_fx[3] - max_fx[0]) / max_fx[0];
        md << "| pre-bending lowers in-plane tearing strength, about 17% at Delta_y = 3 mm | max "
              "F_x "
           << fixed(max_fx[0], 0) << " -> " << fixed(max_fx[3], 0) << " N (" << fixed(drop, 1)
           << "%) | " << verdict(falls)
           << (falls && std::fabs(drop + 16.7) > 8 ? ", but the drop is larger" : "") << " |\n";
    }
    auto fz20 = [&](const std::string& name) {
        return v.contains(name) && v[name]["fz_at_20mm_N"].is_number()
                   ? v[name]["fz_at_20mm_N"].get<double>()
                   : std::nan("");
    };
    if (v.contains("tear-z-dy0") && v.contains("tear-z-dy3")) {
        const double a = fz20("tear-z-dy0"), b = fz20("tear-z-dy3");
        md << "| pre-bending raises the through-thickness tearing resistance | F_z at Delta_z = 20 "
              "mm: "
           << fixed(a, 1) << " N (Delta_y = 0) -> " << fixed(b, 1) << " N (Delta_y = 3 mm) | "
           << verdict(b > a) << " |\n";
    }
    if (v.contains("tear-z-dy0") && v.contains("tear-z-confined")) {
        const double a = v["tear-z-dy0"]["max_fz_N"], b = v["tear-z-confined"]["max_fz_N"];
        md << "| confinement (u_x = 0) lowers the through-thickness tearing strength | max F_z "
           << fixed(a, 0) << " N unconfined, " << fixed(b, 0) << " N confined | " << verdict(b < a)
           << " |\n";
    }
    if (v.contains("mixed") && v["mixed"].contains("crack_angle_deg")) {
        const double angle = v["mixed"]["crack_angle_deg"];
        md << "| the mixed-mode crack leaves the notch tip at an angle | " << fixed(angle, 1)
           << " deg | " << verdict(std::fabs(angle) >= 10) << " |\n";
    }
    if (v.contains("mode1") && v["mode1"].contains("crack_top_y_mm")) {
        md << "| the mode-I crack runs straight from the notch tip to the apex | reaches y = "
           << fixed(v["mode1"]["crack_top_y_mm"].get<double>(), 1) << " mm, max |x| "
           << fixed(v["mode1"]["crack_max_abs_x_mm"].get<double>(), 1) << " mm | "
           << verdict(v["mode1"]["crack_top_y_mm"].get<double>() > 65 &&
                      v["mode1"]["crack_max_abs_x_mm"].get<double>() < 8)
           << " |\n";
    }
    md << "\nLikely reasons where the model and the study part (none of them tuned away; every "
          "case uses the same "
          "parameters):\n\n"
          "- **Rate.** The study's curves peak at 3.4-4.4 mm of Delta_x, several times what a "
          "quasi-static model "
          "of this stiffness needs; an explicit run far above the physical rate, with the grips "
          "running ahead of "
          "the body, is one explanation. Here the rate scale is 3000 with light damping, and the "
          "coarse mode-I "
          "test shows curves at rate scales 375 and 750 within 5% of adaptive dynamic relaxation; "
          "faster runs "
          "depart from it. "
       << (rate_study
               ? "The loading-rate study above shows what a higher rate alone does to the "
                 "in-plane tearing curves: max F_x and Delta_x at max beside the study's, and the "
                 "drive's inertial jolt.\n"
               : "`--rate-study` shows what a higher rate alone does (not in this run).\n")
       << "- **Pre-bending cracks the specimen.** With s0 = sigma_max / E the mode-I peak comes at "
          "about 1.4 mm of "
          "apex travel (quick) and the crack then runs to the apex, so Delta_y = 2-3 mm leaves "
          "little ligament for "
          "tearing: max F_x falls far more than the study's 17%.\n"
          "- **Thickness.** Three particle layers over 20 mm cannot resolve a through-thickness "
          "(mode III) crack: "
          "the z tearing here is mostly shear of three bonded sheets, and the first broken bonds "
          "appear at the "
          "grips. A true 3D lattice (`thickness: lattice`) is the case format's answer"
       << (thickness_study ? ": the thickness study above runs the z cases with it.\n"
                           : "; `--thickness-study` runs the z cases with it (not in this run).\n")
       << "- **Boundary conditions the study leaves open.** The grips (2.5 spacings), the apex "
          "held in x, y and z "
          "during tearing (free in x, the anti-symmetric z drive is a rigid rotation), and Delta_x "
          "/ Delta_z as "
          "one support's displacement are decisions; confinement u_x = 0 blocks the rotation that "
          "relieves the "
          "unconfined specimen, which is why it raises F_z here.\n"
          "- **Horizon.** G0 = pi c s0^2 delta^5 / 10 grows with the horizon, so the quick run "
          "(delta = 7.5 mm) "
          "is tougher than the full one (3.75 mm).\n";
    if (v.contains("mixed") && v["mixed"].contains("notch_sliding_over_opening")) {
        const auto& m = v["mixed"];
        md << "- **Shear in a bond-based model.** The mixed-mode specimen is loaded in mixed mode: "
              "across the notch "
              "near its tip the sliding is "
           << fixed(m["notch_sliding_over_opening"].get<double>(), 2) << " of the opening (mode I: "
           << (v.contains("mode1") && v["mode1"].contains("notch_sliding_over_opening")
                   ? fixed(v["mode1"]["notch_sliding_over_opening"].get<double>(), 2)
                   : std::string("not run"))
           << "), for which the maximum tangential stress criterion expects a kink of about "
           << fixed(m["mts_kink_angle_deg"].get<double>(), 0)
           << " degrees; the crack here leaves at " << fixed(m["crack_angle_deg"].get<double>(), 1)
           << " degrees. PMB bonds fail by stretch alone, and the bonds that straddle the notch "
              "plane just ahead of "
              "the tip are stretched by the opening and the sliding together (a bond inclined "
              "across the plane sees "
              "both), so the plane itself stays the most stretched path. Bond-based models with a "
              "stretch criterion "
              "are known to be weak in shear-dominated mixed-mode fracture; shear- or "
              "rotation-enriched "
              "formulations and shear damage rules have been proposed for it. Variants of "
              "scb-mixed run with `peridyn "
              "run` while this report was written behave the same: adaptive dynamic relaxation at "
              "the study's "
              "spacing and a true 3D lattice at the quick spacing grow the crack along x = 0 "
              "(within one spacing); "
              "without the surface correction the specimen fails under the loading point first.\n";
    }
    md << "\n";
    return md.str();
}

}  // namespace

int reproduce_command(const ReproduceOptions& o) {
    const fs::path out(o.out_dir);
    std::error_code ec;
    fs::create_directories(out / "curves", ec);
    fs::create_directories(out / "damage", ec);
    if (ec) {
        std::fprintf(stderr, "cannot create %s: %s\n", o.out_dir.c_str(), ec.message().c_str());
        return io_error;
    }
    const std::vector<std::string> names = {
        "scb-mode1",  "scb-mixed",  "tear-x-dy0", "tear-x-dy1", "tear-x-dy2",     "tear-x-dy3",
        "tear-z-dy0", "tear-z-dy1", "tear-z-dy2", "tear-z-dy3", "tear-z-confined"};
    const double factor = o.quick ? 2.0 : 1.0;

    // Load and transform every case first, so a bad file stops the run before any work.
    std::vector<CaseRun> runs;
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
        auto loaded = load_case(doc);
        if (!loaded.ok()) {
            print_errors(file.string(), loaded.errors);
            return invalid_case;
        }
        runs.push_back({name, doc, *loaded.value, {}, {}, {}, 0});
    }

    ProgressBar bar(stderr, false);
    const auto t_all = std::chrono::steady_clock::now();
    // The pre-bend stage of tear-x-dyN and tear-z-dyN is the same problem: run it once.
    std::map<char, Checkpoint> prebend;
    for (std::size_t k = 0; k < runs.size(); ++k) {
        auto& r = runs[k];
        const auto t0 = std::chrono::steady_clock::now();
        ReproduceObserver obs(bar, int(k), int(runs.size()), r.name);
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
        if (!report_run(r, 16, obs)) return run_failed;
        write_curve(out / "curves" / (r.name + ".csv"), r);
        write_damage_vtu(out / "damage" / (r.name + "-final.vtu"), r.final_state);
        write_damage_xy(out / "damage" / (r.name + "-final.xyd"), r.final_state);
        std::ofstream(out / "curves" / (r.name + ".summary.json"))
            << r.summary.to_json().dump(2) << '\n';
    }
    const double total_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_all).count();

    auto find = [&](const std::string& name) -> CaseRun* {
        for (auto& r : runs)
            if (r.name == name) return &r;
        return nullptr;
    };

    json validation;
    std::ostringstream report;
    const Case* any = runs.empty() ? nullptr : &runs.front().c;
    if (!any) {
        std::fprintf(stderr, "no case selected\n");
        return invalid_case;
    }
    const double h = any->discretization.spacing, delta = any->discretization.horizon;
    const double E = any->material.E;
    const double s0 = critical_stretch(*any), cmicro = micromodulus(*any);
    const double G0 = pmb::energy_release_rate(cmicro, s0, delta);
    const double R = any->geometry.radius, t = any->geometry.thickness,
                 a = any->geometry.notch_length;

    // A study's variant of a case: loaded, run from the start, timed.
    auto run_variant = [&](const json& doc, const std::string& label, int index, int total,
                           CaseRun& v) -> int {
        auto loaded = load_case(doc);
        if (!loaded.ok()) {
            print_errors(label, loaded.errors);
            return invalid_case;
        }
        v.name = label;
        v.document = doc;
        v.c = *loaded.value;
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
    };

    // Mode I and mixed mode: peaks, crack paths, LEFM.
    std::ostringstream bending_md;
    for (const std::string name : {"scb-mode1", "scb-mixed"}) {
        CaseRun* r = find(name);
        if (!r) continue;
        const auto o = observable_index(r->c, "apex_Fy");
        const Peak p = peak_of(r->curve, o, -1);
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
        std::ofstream cp(out / "curves" / (name + "-crack-path.csv"));
        cp << "x_mm,y_mm,particles\n";
        for (const auto& q : path.points)
            cp << q.x_m * 1e3 << ',' << q.y_m * 1e3 << ',' << q.particles << '\n';
        bending_md << "| " << name << " | " << fixed(std::fabs(p.force_N), 0) << " | "
                   << fixed(std::fabs(p.displacement_m) * 1e3, 3) << " | "
                   << fixed(path.angle_at_start_deg, 1) << " | " << fixed(path.top_y_m * 1e3, 1)
                   << " | " << fixed(path.max_abs_x_m * 1e3, 1) << " |\n";
    }
    // Mode mixity at the notch tip: each bending case again, stopped at 40% of
    // its peak's apex displacement (before the crack starts), and the mean
    // sliding / opening across the notch within 3 spacings below its tip.
    std::ostringstream mixity_md;
    for (const std::string name : {"scb-mode1", "scb-mixed"}) {
        CaseRun* r = find(name);
        if (!r) continue;
        const Peak p = peak_of(r->curve, observable_index(r->c, "apex_Fy"), -1);
        json doc = r->document;
        auto& end = doc["stages"][0]["end"];
        if (end.value("type", "") != "displacement") continue;
        end["value"] = 0.4 * p.displacement_m;
        CaseRun v;
        if (const int rc = run_variant(doc, name + " at 40% of peak", 0, 1, v); rc != ok) return rc;
        const NotchTipMixity m = notch_tip_mixity(v.final_state, a, h, 3 * h);
        const std::string key = name == "scb-mode1" ? "mode1" : "mixed";
        const double kink = std::fabs(mts_kink_angle_deg(m.ratio()));
        validation[key]["notch_sliding_over_opening"] = m.ratio();
        validation[key]["mts_kink_angle_deg"] = kink;
        validation[key]["mixity_broken_bonds"] = v.summary.broken_bonds;
        mixity_md << "| " << name << " | " << fixed(std::fabs(0.4 * p.displacement_m) * 1e3, 3)
                  << " | " << num(m.opening_m * 1e6, 3) << " | " << num(m.sliding_m * 1e6, 3)
                  << " | " << fixed(m.ratio(), 2) << " | " << fixed(kink, 1) << " | "
                  << fixed(validation[key]["crack_angle_deg"].get<double>(), 1) << " | "
                  << v.summary.broken_bonds << " |\n";
    }
    // LEFM: K_Ic = Y P sqrt(pi a) / (2 R t), K_Ic = sqrt(E G0), Y = 6.1 for a/R = 0.5, S/R = 0.75.
    const double Y = 6.1;
    const double K_Ic = std::sqrt(E * G0);
    const double P_lefm = K_Ic * 2 * R * t / (Y * std::sqrt(std::numbers::pi * a));
    validation["mode1"]["lefm_peak_N"] = P_lefm;
    validation["model"] = {{"G0_J_m2", G0},          {"K_Ic_Pa_sqrt_m", K_Ic},
                           {"critical_stretch", s0}, {"micromodulus", cmicro},
                           {"horizon_m", delta},     {"spacing_m", h}};

    // Table 1: in-plane tearing.
    std::ofstream t1csv(out / "table1.csv");
    t1csv.precision(10);
    t1csv << "delta_y_mm,delta_x_stage1_mm,delta_x_at_max_mm,max_fx_N,study_delta_x_stage1_mm,"
             "study_delta_x_at_max_mm,"
             "study_max_fx_N,rel_diff\n";
    std::ostringstream t1md;
    t1md << "| Delta_y (mm) | Delta_x stage 1 (mm) | study | total Delta_x at max F_x (mm) | study "
            "| max F_x (N) | study | rel. diff |\n"
         << "|---|---|---|---|---|---|---|---|\n";
    std::vector<double> max_fx;
    for (const auto& row : study_table1) {
        CaseRun* r = find("tear-x-dy" + std::to_string(row.dy_mm));
        if (!r) continue;
        const TearXRow tx = tear_x_row(r->c, r->curve, observable_index(r->c, "right_support_Fx"));
        const double dx1 = tx.dx_stage1_m;
        const Peak& p = tx.peak;
        const double rel = (std::fabs(p.force_N) - row.max_fx_N) / row.max_fx_N;
        max_fx.push_back(std::fabs(p.force_N));
        t1csv << row.dy_mm << ',' << dx1 * 1e3 << ',' << p.displacement_m * 1e3 << ','
              << std::fabs(p.force_N) << ',' << row.dx_stage1_mm << ',' << row.dx_at_max_mm << ','
              << row.max_fx_N << ',' << rel << '\n';
        t1md << "| " << row.dy_mm << " | " << fixed(dx1 * 1e3, 2) << " | "
             << fixed(row.dx_stage1_mm, 2) << " | " << fixed(p.displacement_m * 1e3, 2) << " | "
             << fixed(row.dx_at_max_mm, 2) << " | " << fixed(std::fabs(p.force_N), 0) << " | "
             << row.max_fx_N << " | " << fixed(100 * rel, 1) << "% |\n";
    }
    std::ofstream(out / "table1.md") << t1md.str();

    // Loading-rate study: the same tearing cases, every stage at one higher rate.
    std::ostringstream ratemd;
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
        std::vector<double> scales{runs.front().c.solver.rate_scale};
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
                    if (const int rc = run_variant(doc, label, int(row.dy_mm), 4, v); rc != ok)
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
        for (const double scale : scales) {
            const auto& f = fx_at[scale];
            const auto& x = dx_at[scale];
            if (f.size() != 4) continue;
            ratemd << "- rate scale " << num(scale, 3) << ": max F_x " << fixed(f[0], 0)
                   << " N at Delta_y = 0 (study 827), "
                   << "Delta_x at max " << fixed(x[0], 2)
                   << " mm (study 3.36); pre-bending to 3 mm changes max F_x by "
                   << fixed(100 * (f[3] - f[0]) / f[0], 1) << "% (study -16.7%).\n";
        }
    }

    // Through-thickness tearing.
    std::ofstream tz(out / "tear-z.csv");
    tz.precision(10);
    tz << "delta_y_mm,confined,max_fz_N,delta_z_at_max_mm,fz_at_20mm_N,first_break_dz_mm,"
          "separation_dz_mm\n";
    std::ostringstream tzmd;
    tzmd << "| case | Delta_y (mm) | confined | max F_z (N) | Delta_z at max (mm) | F_z at Delta_z "
            "= 20 mm (N) | first broken bond at Delta_z (mm) | separation at Delta_z (mm) |\n"
         << "|---|---|---|---|---|---|---|---|\n";
    for (const std::string& name : tear_z_cases) {
        CaseRun* r = find(name);
        if (!r) continue;
        const bool confined = name == "tear-z-confined";
        const int dy = confined ? 0 : name.back() - '0';
        const TearZRow zr = tear_z_row(r->c, r->curve);
        const Peak& p = zr.peak;
        const double f20 = zr.fz_at_20mm_N, first_break = zr.first_break_m,
                     separation = zr.separation_m;
        tz << dy << ',' << (confined ? 1 : 0) << ',' << std::fabs(p.force_N) << ','
           << std::fabs(p.displacement_m) * 1e3 << ',' << f20 << ',' << first_break * 1e3 << ','
           << separation * 1e3 << '\n';
        tzmd << "| " << name << " | " << dy << " | " << (confined ? "yes" : "no") << " | "
             << fixed(std::fabs(p.force_N), 0) << " | "
             << fixed(std::fabs(p.displacement_m) * 1e3, 2) << " | " << fixed(f20, 1) << " | "
             << fixed(first_break * 1e3, 2) << " | " << fixed(separation * 1e3, 2) << " |\n";
        validation[name]["max_fz_N"] = std::fabs(p.force_N);
        validation[name]["fz_at_20mm_N"] = std::isfinite(f20) ? json(f20) : json(nullptr);
    }
    std::ofstream(out / "tear-z.md") << tzmd.str();

    // Thickness study: the through-thickness tearing cases again with a true 3D
    // lattice through the thickness (spacing h in z too) instead of the layers.
    std::ostringstream thickmd;
    if (o.thickness_study) {
        std::ofstream tcsv(out / "thickness-study.csv");
        tcsv.precision(10);
        tcsv << "thickness,delta_y_mm,confined,max_fz_N,delta_z_at_max_mm,fz_at_20mm_N,first_break_"
                "dz_mm,"
                "separation_dz_mm,particles,bonds,steps,wall_s\n";
        thickmd << "| thickness | case | particles | max F_z (N) | Delta_z at max (mm) | F_z at "
                   "Delta_z = 20 mm (N) "
                   "| first broken bond at Delta_z (mm) | separation at Delta_z (mm) "
                   "|\n|---|---|---|---|---|---|---|---|\n";
        const std::vector<std::string>& names = tear_z_cases;
        std::map<std::string, std::map<std::string, TearZRow>> rows;  // thickness -> case -> row
        for (const std::string thickness : {"layers", "lattice"}) {
            for (std::size_t k = 0; k < names.size(); ++k) {
                CaseRun* base = find(names[k]);
                if (!base) continue;
                const CaseRun* r = base;
                CaseRun v;
                if (thickness == "lattice") {
                    json doc = base->document;
                    doc["discretization"]["thickness"] = {{"mode", "lattice"}};
                    if (const int rc =
                            run_variant(doc, names[k] + " lattice", int(k), int(names.size()), v);
                        rc != ok)
                        return rc;
                    write_curve(out / "curves" / (names[k] + "-lattice.csv"), v);
                    write_damage_vtu(out / "damage" / (names[k] + "-lattice-final.vtu"),
                                     v.final_state);
                    r = &v;
                }
                const TearZRow zr = tear_z_row(r->c, r->curve);
                rows[thickness][names[k]] = zr;
                const bool confined = names[k] == "tear-z-confined";
                tcsv << thickness << ',' << (confined ? 0 : names[k].back() - '0') << ','
                     << (confined ? 1 : 0) << ',' << std::fabs(zr.peak.force_N) << ','
                     << std::fabs(zr.peak.displacement_m) * 1e3 << ',' << zr.fz_at_20mm_N << ','
                     << zr.first_break_m * 1e3 << ',' << zr.separation_m * 1e3 << ','
                     << r->summary.particles << ',' << r->summary.bonds << ',' << r->summary.steps
                     << ',' << r->wall_s << '\n';
                thickmd << "| " << thickness << (thickness == "layers" ? " (main runs)" : "")
                        << " | " << names[k] << " | " << r->summary.particles << " | "
                        << fixed(std::fabs(zr.peak.force_N), 0) << " | "
                        << fixed(std::fabs(zr.peak.displacement_m) * 1e3, 2) << " | "
                        << fixed(zr.fz_at_20mm_N, 1) << " | " << fixed(zr.first_break_m * 1e3, 2)
                        << " | " << fixed(zr.separation_m * 1e3, 2) << " |\n";
            }
        }
        thickmd << "\n";
        for (const auto& [thickness, by_case] : rows) {
            if (by_case.size() != names.size()) continue;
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
    }
    std::ofstream(out / "validation.json") << validation.dump(2) << '\n';

    // Plots.
    if (have_gnuplot()) {
        std::ostringstream gp;
        gp << "set terminal pngcairo size 900,600 noenhanced\nset datafile separator ','\nset key "
              "autotitle columnhead\n"
           << "set grid\n";
        auto plot = [&](const std::string& png, const std::string& title, const std::string& xl,
                        const std::vector<std::pair<std::string, std::string>>& series,
                        const std::string& xcol, const std::string& ycol, double xsign) {
            bool any_series = false;
            for (const auto& [file, label] : series)
                any_series |= fs::exists(out / "curves" / file);
            if (!any_series) return;
            gp << "set output '" << png << "'\nset title '" << title << "'\nset xlabel '" << xl
               << "'\nset ylabel 'force (N)'\nplot ";
            bool first = true;
            for (const auto& [file, label] : series) {
                if (!fs::exists(out / "curves" / file)) continue;
                gp << (first ? "" : ", ") << "'curves/" << file << "' using (" << xsign
                   << "*1000*column('" << xcol << "')):(abs(column('" << ycol
                   << "'))) with lines lw 2 title '" << label << "'";
                first = false;
            }
            gp << "\n";
        };
        plot("mode1-mixed.png", "SCB bending: apex force vs apex displacement",
             "apex displacement -Delta_y (mm)",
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
        plot("tear-x.png", "In-plane tearing: F_x at the right support vs Delta_x", "Delta_x (mm)",
             tx, "right_support_Fx_displacement_m", "right_support_Fx_force_N", 1);
        plot("tear-z.png", "Through-thickness tearing: F_z vs Delta_z", "Delta_z (mm)", tzs,
             "right_support_Fz_displacement_m", "right_support_Fz_force_N", -1);
        gp << "set datafile separator whitespace\nunset key\nset size ratio -1\nset palette "
              "defined (0 '#2040a0', 0.5 '#f0e040', 1 '#c01010')\n"
           << "set cbrange [0:1]\nset xlabel 'x (mm)'\nset ylabel 'y (mm)'\n";
        for (const auto& r : runs)
            gp << "set output 'damage/" << r.name << "-final.png'\nset title 'damage, " << r.name
               << ", middle layer, final state'\nplot 'damage/" << r.name
               << "-final.xyd' using 1:2:3 with points pt 7 ps 0.6 lc palette\n";
        run_gnuplot(out, gp.str());
    }

    // The report.
    const auto& d = any->discretization;
    report << "# peridyn reproduction of the PVC-foam SCB study\n\n"
           << "Generated by `peridyn reproduce" << (o.quick ? " --quick" : "") << "` in "
           << fixed(total_s, 0) << " s with " << (runs.front().summary.threads) << " thread(s).\n\n"
           << "## Discretization and decisions\n\n"
           << "- spacing h = " << h * 1e3 << " mm"
           << (o.quick ? " (quick: twice the study's 1.25 mm)" : " (the study's)")
           << ", horizon delta = " << delta * 1e3 << " mm (3 h), " << runs.front().summary.particles
           << " particles, " << runs.front().summary.bonds << " bonds.\n"
           << "- thickness: " << runs.front().summary.thickness_treatment << ".\n"
           << "- volume correction: "
           << (d.partial_volume ? "partial (LAMMPS linear rule)" : "none")
           << "; surface correction: " << (d.surface_correction ? "energy method" : "none") << ".\n"
           << "- material: E = " << E / 1e6 << " MPa, rho = " << any->material.density
           << " kg/m^3, s0 = sigma_max/E = " << num(s0, 5)
           << "; micromodulus c = 12E/(pi delta^4) = " << num(cmicro, 5)
           << "; implied G0 = pi c s0^2 delta^5/10 = " << num(G0, 4) << " J/m^2.\n"
           << "- solver: " << runs.front().summary.integrator << ", rate scale "
           << num(runs.front().c.solver.rate_scale) << " (bending "
           << num(2.0 * runs.front().c.solver.rate_scale, 4) << " mm/min, tearing "
           << num(20.0 * runs.front().c.solver.rate_scale, 4)
           << " mm/min), dt = " << num(runs.front().summary.dt, 4) << " s (stable bound "
           << num(runs.front().summary.stable_dt, 4) << " s).\n"
           << "- grips: every particle within "
           << num(runs.front().c.regions.at("apex").radius * 1e3, 4)
           << " mm (2.5 spacings) of the loading or support line, through the thickness; "
              "mixed-mode left support at x = -15 mm;\n"
           << "  in-plane tearing moves the supports apart (left -x, right +x), through-thickness "
              "tearing left +z, right -z;\n"
           << "  Delta_x and Delta_z are the right support's mean displacement, F its reaction "
              "force.\n\n"
           << "## Mode I and mixed mode\n\n"
           << "| case | peak force (N) | apex displacement at peak (mm) | crack angle at notch tip "
              "(deg from +y) | crack reaches y (mm) | max |x| of crack line (mm) |\n"
           << "|---|---|---|---|---|---|\n"
           << bending_md.str() << "\n"
           << "LEFM estimate of the mode-I peak from the model's own G0: K_Ic = sqrt(E G0) = "
           << num(K_Ic, 4) << " Pa m^0.5, P = K_Ic 2 R t / (Y sqrt(pi a)) with Y = 6.1: **"
           << fixed(P_lefm, 0) << " N**";
    if (validation.contains("mode1") && validation["mode1"].contains("peak_N"))
        report << " vs the model's " << fixed(validation["mode1"]["peak_N"].get<double>(), 0)
               << " N ("
               << fixed(100 * (validation["mode1"]["peak_N"].get<double>() - P_lefm) / P_lefm, 1)
               << "%)";
    report << ".\n\n";
    if (!mixity_md.str().empty())
        report << "Mode mixity at the notch tip, from the model itself: each bending case rerun to "
                  "40% of its peak's "
                  "apex displacement, and the mean displacement jump across the notch over the "
                  "particle pairs within "
                  "3 spacings below its tip (opening [u_x], sliding [u_y]). Near a crack tip "
                  "sliding / opening "
                  "estimates K_II / K_I; the maximum tangential stress criterion (Erdogan & Sih) "
                  "turns that into the "
                  "kink angle LEFM expects.\n\n"
               << "| case | apex displacement (mm) | opening (um) | sliding (um) | sliding / "
                  "opening | MTS kink angle "
                  "(deg) | crack angle in this run (deg) | bonds broken by then "
                  "|\n|---|---|---|---|---|---|---|---|\n"
               << mixity_md.str() << "\n";
    report << "![bending](mode1-mixed.png)\n\n"
           << "## In-plane tearing (Table 1)\n\n"
           << t1md.str() << "\n![tear-x](tear-x.png)\n\n";
    if (max_fx.size() == 4)
        report << "Pre-bending to Delta_y = 3 mm changes max F_x by "
               << fixed(100 * (max_fx[3] - max_fx[0]) / max_fx[0], 1) << "% (study: -16.7%).\n\n";
    if (!o.rate_study.empty())
        report << "### Loading-rate study (labelled as such)\n\n"
               << "The same four in-plane tearing cases, every stage run at one rate scale for all "
                  "cases (the bending "
                  "stage too), at the main runs' scale and at each scale given to `--rate-study`. "
                  "Nothing else "
                  "changes: this shows how loading rate alone moves the curves relative to the "
                  "study's. "
                  "Curves: `curves/tear-x-dyN-rateS.csv`; figures: `rate-study.csv`.\n\n"
               << ratemd.str() << "\n";
    report << "## Through-thickness tearing\n\n"
           << tzmd.str() << "\n![tear-z](tear-z.png)\n\n"
           << "Zones: no crack until the first broken bond of the tearing stage; crack propagation "
              "until complete "
              "separation, taken as the force staying below 2% of its peak.\n\n";
    if (o.thickness_study)
        report << "### Thickness study (labelled as such)\n\n"
               << "The same through-thickness tearing cases with a true 3D lattice through the "
                  "thickness (spacing "
               << num(h * 1e3, 3) << " mm in z as in x and y: " << std::llround(t / h)
               << " particle planes over the 20 mm, every plane bonded to its neighbours within "
                  "the horizon) "
                  "instead of the main runs' layers. Everything else is unchanged. Curves: "
                  "`curves/tear-z-*-lattice.csv`; damage: `damage/tear-z-*-lattice-final.vtu`; "
                  "figures: "
                  "`thickness-study.csv`.\n\n"
               << thickmd.str() << "\n";
    report << comparison_with_study(validation, max_fx, o.thickness_study, !o.rate_study.empty())
           << "## Run log\n\n| case | steps | wall (s) | broken bonds |\n|---|---|---|---|\n";
    for (const auto& r : runs)
        report << "| " << r.name << " | " << r.summary.steps << " | " << fixed(r.wall_s, 1) << " | "
               << r.summary.broken_bonds << " |\n";
    report << "\nCurves: `curves/*.csv`; final damage fields: `damage/*-final.vtu` (ParaView) and "
              "`damage/*-final.png`.\n";
    std::ofstream(out / "report.md") << report.str();
    std::fprintf(stderr, "wrote %s (total %.0f s)\n", (out / "report.md").c_str(), total_s);
    return ok;
}

}  // namespace peridyn::cli
