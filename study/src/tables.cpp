// The study's tables from its members' results: bending, Table 1, through-thickness
// tearing per variant, the mixed-mode support sweep, the rate and thickness studies.
#include <cmath>
#include <numbers>
#include <sstream>

#include "analysis.hpp"
#include "format.hpp"
#include "peridyn/pmb.hpp"

namespace peridyn::study {

using nlohmann::json;
using namespace detail;

namespace {

std::vector<std::string> split(const std::string& header) {
    std::vector<std::string> cells;
    std::stringstream in(header);
    for (std::string c; std::getline(in, c, ',');) cells.push_back(c);
    return cells;
}

// A markdown row for a member that has not finished: its first cell, then "pending".
std::string pending_row(const std::string& first, int columns) {
    std::string row = "| " + first + " | pending |";
    for (int k = 2; k < columns; ++k) row += "  |";
    return row + "\n";
}

template <class... T>
std::vector<std::string> cells(const T&... v) {
    return {cell(v)...};
}

// The quasi-static reference run of a main run: whether the plan has one, and its
// result once finished.
struct QuasiStatic {
    bool planned = false;
    const MemberResult* result = nullptr;
};
QuasiStatic quasi_static_of(const Analysis& a, const Run& r) {
    const std::string key = r.member->key + "/quasi-static";
    return {a.plan.find(key) != nullptr, a.result(key)};
}
// Its markdown cell: the value, "pending", or "-" (not run).
std::string quasi_static_md(const QuasiStatic& q, double value, int decimals) {
    if (q.result) return fixed(value, decimals);
    return q.planned ? "pending" : "-";
}

Mixity mixity_of(const Analysis& a, const Member& parent) {
    Mixity mx;
    const MemberResult* pr = a.result(parent.key);
    const MemberResult* r = a.result(parent.key + "/mixity");
    if (!pr || !r || !r->has_mixity) return mx;
    const Peak p = peak_of(pr->curve, observable_index(*parent.loaded, "apex_Fy"), -1);
    mx.m = r->mixity;
    mx.kink_deg = std::fabs(mts_kink_angle_deg(mx.m.ratio()));
    mx.apex_mm = std::fabs(0.4 * p.displacement_m) * 1e3;
    mx.broken = r->summary.broken_bonds;
    mx.measured = true;
    return mx;
}

// Bending, Table 1, through-thickness tearing of one variant.
void analyse_variant(Analysis& a, VariantView& var) {
    json& validation = var.validation;
    validation = json::object();
    const Case& any = var.runs.front().c();
    const double h = any.discretization.spacing, delta = any.discretization.horizon;
    const double E = any.material.E, s0 = critical_stretch(any), cmicro = micromodulus(any);
    const double G0 = pmb::energy_release_rate(cmicro, s0, delta);
    const double R = any.geometry.radius, t = any.geometry.thickness;
    const double notch = any.geometry.notch_length;

    std::ostringstream bending_md, mixity_md;
    for (const std::string name : {"scb-mode1", "scb-mixed"}) {
        const Run* r = var.find(name);
        if (!r) continue;
        if (!r->result) {
            bending_md << pending_row(name, 7);
            continue;
        }
        const auto ob = observable_index(r->c(), "apex_Fy");
        const Peak p = peak_of(r->result->curve, ob, -1);
        const CrackPath& path = r->result->crack;
        const std::string key = name == "scb-mode1" ? "mode1" : "mixed";
        validation[key]["peak_N"] = std::fabs(p.force_N);
        validation[key]["displacement_at_peak_mm"] = std::fabs(p.displacement_m) * 1e3;
        validation[key]["crack_angle_deg"] = path.angle_at_start_deg;
        validation[key]["crack_top_y_mm"] = path.top_y_m * 1e3;
        validation[key]["crack_length_mm"] = crack_length(r->c(), path) * 1e3;
        validation[key]["crack_fit_length_mm"] = crack_fit_length(r->c()) * 1e3;
        validation[key]["crack_max_abs_x_mm"] = path.max_abs_x_m * 1e3;
        json pts = json::array();
        for (const auto& q : path.points) pts.push_back({q.x_m * 1e3, q.y_m * 1e3});
        validation[key]["crack_path_mm"] = pts;
        const QuasiStatic qs = quasi_static_of(a, *r);
        double qs_peak = 0;
        if (qs.result) {
            const Peak q = peak_of(qs.result->curve, ob, -1);
            qs_peak = std::fabs(q.force_N);
            validation[key]["quasi_static_peak_N"] = qs_peak;
            validation[key]["quasi_static_displacement_at_peak_mm"] = std::fabs(q.displacement_m) * 1e3;
            validation[key]["quasi_static_wall_s"] = qs.result->wall_s;
        }
        std::ostringstream cp;
        cp << "x_mm,y_mm,particles\n";
        for (const auto& q : path.points)
            cp << q.x_m * 1e3 << ',' << q.y_m * 1e3 << ',' << q.particles << '\n';
        a.files.push_back({Plan::curves_dir(var.name) + "/" + name + "-crack-path.csv", cp.str()});
        bending_md << "| " << name << " | " << fixed(std::fabs(p.force_N), 0) << " | "
                   << fixed(std::fabs(p.displacement_m) * 1e3, 3) << " | "
                   << fixed(path.angle_at_start_deg, 1) << " | " << fixed(path.top_y_m * 1e3, 1)
                   << " | " << fixed(path.max_abs_x_m * 1e3, 1) << " | "
                   << quasi_static_md(qs, qs_peak, 0) << " |\n";
    }
    for (const std::string name : {"scb-mode1", "scb-mixed"}) {
        const Run* r = var.find(name);
        if (!r || !a.plan.find(r->member->key + "/mixity")) continue;
        const Mixity mx = mixity_of(a, *r->member);
        if (!mx.measured) {
            mixity_md << pending_row(name, 8);
            continue;
        }
        var.mixity[name] = mx;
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
    const double P_lefm = K_Ic * 2 * R * t / (Y * std::sqrt(std::numbers::pi * notch));
    validation["mode1"]["lefm_peak_N"] = P_lefm;
    validation["model"] = {{"G0_J_m2", G0},          {"K_Ic_Pa_sqrt_m", K_Ic},
                           {"critical_stretch", s0}, {"micromodulus", cmicro},
                           {"horizon_m", delta},     {"spacing_m", h}};

    // Table 1: in-plane tearing.
    Table t1;
    t1.name = "table1" + var.suffix;
    t1.columns = split(
        "delta_y_mm,delta_x_stage1_mm,delta_x_at_max_mm,max_fx_N,study_delta_x_stage1_mm,"
        "study_delta_x_at_max_mm,study_max_fx_N,rel_diff,qs_delta_x_at_max_mm,qs_max_fx_N,"
        "qs_rel_diff");
    std::ostringstream t1md;
    t1md << "| Delta_y (mm) | Delta_x stage 1 (mm) | study | total Delta_x at max F_x (mm) | study "
            "| max F_x (N) | study | rel. diff | quasi-static max F_x (N) |\n"
         << "|---|---|---|---|---|---|---|---|---|\n";
    for (const auto& row : kStudyTable1) {
        const Run* r = var.find("tear-x-dy" + std::to_string(row.dy_mm));
        if (!r) continue;
        if (!r->result) {
            t1.pending.push_back(r->member->key);
            t1md << pending_row(std::to_string(row.dy_mm), 9);
            continue;
        }
        const TearXRow tx = tear_x_row(r->c(), r->result->curve);
        const double dx1 = tx.dx_stage1_m;
        const Peak& p = tx.peak;
        const double rel = (std::fabs(p.force_N) - row.max_fx_N) / row.max_fx_N;
        var.max_fx.push_back(std::fabs(p.force_N));
        validation["tear-x-dy" + std::to_string(row.dy_mm)] = {
            {"max_fx_N", std::fabs(p.force_N)},
            {"delta_x_at_max_mm", p.displacement_m * 1e3},
            {"delta_x_stage1_mm", dx1 * 1e3}};
        t1.rows.push_back(cells(row.dy_mm, dx1 * 1e3, p.displacement_m * 1e3, std::fabs(p.force_N),
                                row.dx_stage1_mm, row.dx_at_max_mm, row.max_fx_N, rel));
        // The quasi-static reference (empty cells without one); qs_rel_diff is the
        // rate-scaled run against it.
        const QuasiStatic qs = quasi_static_of(a, *r);
        double qs_fx = 0;
        if (qs.result) {
            const TearXRow q = tear_x_row(r->c(), qs.result->curve);
            qs_fx = std::fabs(q.peak.force_N);
            validation["tear-x-dy" + std::to_string(row.dy_mm)]["quasi_static_max_fx_N"] = qs_fx;
            for (const double v : {q.peak.displacement_m * 1e3, qs_fx, (std::fabs(p.force_N) - qs_fx) / qs_fx})
                t1.rows.back().push_back(cell(v));
        } else {
            t1.rows.back().insert(t1.rows.back().end(), 3, "");
        }
        t1md << "| " << row.dy_mm << " | " << fixed(dx1 * 1e3, 2) << " | "
             << fixed(row.dx_stage1_mm, 2) << " | " << fixed(p.displacement_m * 1e3, 2) << " | "
             << fixed(row.dx_at_max_mm, 2) << " | " << fixed(std::fabs(p.force_N), 0) << " | "
             << row.max_fx_N << " | " << fixed(100 * rel, 1) << "% | " << quasi_static_md(qs, qs_fx, 0)
             << " |\n";
    }
    var.t1md = t1md.str();
    t1.markdown = var.t1md;
    a.tables.push_back(std::move(t1));

    // Through-thickness tearing.
    Table tz;
    tz.name = "tear-z" + var.suffix;
    tz.columns = split(
        "delta_y_mm,confined,max_fz_N,delta_z_at_max_mm,fz_at_20mm_N,no_crack_until_dz_mm,"
        "separation_dz_mm,separated");
    std::ostringstream tzmd;
    tzmd << "| case | Delta_y (mm) | confined | max F_z (N) | Delta_z at max (mm) | F_z at Delta_z "
            "= 20 mm (N) | no crack until Delta_z (mm) | complete separation at Delta_z (mm) |\n"
         << "|---|---|---|---|---|---|---|---|\n";
    for (const std::string& name : kTearZCases) {
        const Run* r = var.find(name);
        if (!r) continue;
        if (!r->result) {
            tz.pending.push_back(r->member->key);
            tzmd << pending_row(name, 8);
            continue;
        }
        const bool confined = name == "tear-z-confined";
        const int dy = confined ? 0 : name.back() - '0';
        const TearZRow zr = tear_z_row(r->c(), r->result->curve, r->result->summary);
        var.tear_z[name] = zr;
        const Peak& p = zr.peak;
        tz.rows.push_back(cells(dy, confined ? 1 : 0, std::fabs(p.force_N),
                                std::fabs(p.displacement_m) * 1e3, zr.fz_at_20mm_N,
                                zr.no_crack_until_m * 1e3, zr.separation_m * 1e3,
                                zr.separated ? 1 : 0));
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
    tz.markdown = var.tzmd;
    a.tables.push_back(std::move(tz));

    // The literal variant's time step: the largest difference of the apex force at
    // the same displacement between the study's dt and the stable step, over the
    // largest force.
    const MemberResult* at[2] = {a.result(var.name + "/scb-mode1/dt=stable"),
                                 a.result(var.name + "/scb-mode1/dt=study")};
    if (at[0] && at[1]) {
        const auto ob = observable_index(var.find("scb-mode1")->c(), "apex_Fy");
        double worst = 0, fmax = 0;
        for (const auto& p : at[0]->curve) {
            const double d = std::fabs(p.displacement_m[ob]);
            const double f2 = force_at(at[1]->curve, ob, 0, d);
            fmax = std::max(fmax, std::fabs(p.force_N[ob]));
            if (std::isfinite(f2))
                worst = std::max(worst, std::fabs(std::fabs(p.force_N[ob]) - f2));
        }
        var.dt_check = {{"case", "scb-mode1"},
                        {"apex_travel_mm", kDtCheckTravelM * 1e3},
                        {"dt_stable_s", at[0]->summary.dt},
                        {"dt_study_s", at[1]->summary.dt},
                        {"steps_stable", at[0]->summary.steps},
                        {"steps_study", at[1]->summary.steps},
                        {"wall_s_stable", at[0]->wall_s},
                        {"wall_s_study", at[1]->wall_s},
                        {"max_force_N", fmax},
                        {"max_difference_N", worst},
                        {"max_difference_rel", fmax > 0 ? worst / fmax : 0.0}};
        validation["dt_check"] = var.dt_check;
    }
}

// The mixed-mode sweep's table: scb-mixed with its left support at each of
// kSweepLeftSupportMm, for every variant that runs scb-mixed. The case's own
// position (-15 mm) is the variant's scb-mixed run itself. A crack angle counts
// toward the verdict only where the crack runs at least the length the angle is
// fitted over; a shorter path's slope is a few particles, not a direction.
void mixed_sweep(Analysis& a) {
    std::ostringstream md;
    md << "| variant | left support x (mm) | peak (N) | sliding / opening | MTS kink angle "
          "(deg) | crack angle "
          "(deg from +y) | crack reaches y (mm) |\n|---|---|---|---|---|---|---|\n";
    struct SweepVerdict {
        double largest = 0;  // largest |crack angle| over the positions whose crack runs
        std::vector<std::string> counted, shorter;  // positions; shorter: with how far they run
        double fit_m = 0;
    };
    std::vector<std::pair<std::string, SweepVerdict>> verdicts;
    Table table;
    table.name = "mixed-sweep";
    table.columns = split(
        "variant,left_support_x_mm,peak_N,sliding_over_opening,mts_kink_angle_deg,"
        "crack_angle_deg,crack_length_mm,crack_fit_length_mm");
    for (auto& var : a.variants) {
        const Run* base = var.find("scb-mixed");
        if (!base) continue;
        const double own_x = base->c().regions.at("left_support").a[0] * 1e3;
        SweepVerdict& v = verdicts.emplace_back(var.name, SweepVerdict{}).second;
        for (const double x : kSweepLeftSupportMm) {
            const bool own = std::fabs(x - own_x) < 1e-9;
            const std::string key = own ? base->member->key : base->member->key + "/x=" + num(x, 3);
            const Member* m = a.plan.find(key);
            const MemberResult* r = a.result(key);
            if (!m) continue;
            if (!r) {
                table.pending.push_back(key);
                md << "| " << var.name << " | " << num(x, 3) << " | pending |  |  |  |  |\n";
                continue;
            }
            const Mixity mx = mixity_of(a, *m);
            const Peak p = peak_of(r->curve, observable_index(*m->loaded, "apex_Fy"), -1);
            const CrackPath& path = r->crack;
            const double length = crack_length(*m->loaded, path),
                         fit = crack_fit_length(*m->loaded);
            const double ratio = mx.measured ? mx.m.ratio() : std::nan(""),
                         kink = mx.measured ? mx.kink_deg : std::nan("");
            const bool runs = length >= fit;
            v.fit_m = fit;
            if (runs) {
                v.largest = std::max(v.largest, std::fabs(path.angle_at_start_deg));
                v.counted.push_back(num(x, 3));
            } else {
                v.shorter.push_back(path.points.empty() ? num(x, 3) + " mm (no crack path)"
                                                        : num(x, 3) + " mm (the crack runs " +
                                                              fixed(length * 1e3, 1) + " mm)");
            }
            table.rows.push_back(cells(var.name, x, std::fabs(p.force_N), ratio, kink,
                                       path.angle_at_start_deg, length * 1e3, fit * 1e3));
            md << "| " << var.name << " | " << num(x, 3) << " | " << fixed(std::fabs(p.force_N), 0)
               << " | " << fixed(ratio, 2) << " | " << fixed(kink, 1) << " | "
               << (path.points.empty() ? std::string("no path")
                                       : fixed(path.angle_at_start_deg, 1) +
                                             (runs ? "" : " (path shorter than the fit)"))
               << " | "
               << (path.points.empty() ? std::string("no path") : fixed(path.top_y_m * 1e3, 1))
               << " |\n";
        }
    }
    if (verdicts.empty()) return;
    md << "\n";
    auto list = [](const std::vector<std::string>& xs) {
        std::string out;
        for (std::size_t k = 0; k < xs.size(); ++k)
            out += (k == 0 ? "" : k + 1 == xs.size() ? " and " : ", ") + xs[k];
        return out;
    };
    for (const auto& [name, v] : verdicts) {
        if (v.counted.empty() && v.shorter.empty()) continue;
        md << "- " << name << ": ";
        if (v.counted.empty())
            md << "at no position does the crack run the " << fixed(v.fit_m * 1e3, 1)
               << " mm above the notch tip that its angle is fitted over, so the sweep "
                  "cannot say whether it turns.";
        else
            md << "where the crack runs at least the " << fixed(v.fit_m * 1e3, 1)
               << " mm above the notch tip that its angle is fitted over (left support at "
               << list(v.counted) << " mm), the largest crack angle is " << fixed(v.largest, 1)
               << " degrees: "
               << (v.largest >= 10 ? "the crack turns by 10 degrees or more at some position."
                                   : "no support position turns the crack by 10 degrees or more.");
        if (!v.shorter.empty())
            md << " Shorter paths, not counted: " << list(v.shorter) << ".";
        md << "\n";
    }
    a.sweep_md = md.str();
    table.markdown = a.sweep_md;
    a.tables.push_back(std::move(table));
}

// Loading-rate study: the main in-plane tearing cases, every stage at one rate scale.
void rate_study(Analysis& a) {
    const auto& o = a.plan.options;
    if (o.rate_study.empty()) return;
    const VariantView& mainv = a.variants.front();
    Table table;
    table.name = "rate-study";
    table.columns = split(
        "rate_scale,delta_y_mm,delta_x_stage1_mm,delta_x_at_max_mm,max_fx_N,study_delta_x_at_max_"
        "mm,study_max_fx_N,rel_diff,fx_first_point_N,steps,wall_s");
    std::ostringstream md;
    md << "| rate scale | tearing rate (mm/min) | Delta_y (mm) | Delta_x stage 1 (mm) | "
          "study | Delta_x at max F_x (mm) "
          "| study | max F_x (N) | study | rel. diff | F_x at the tearing stage's first "
          "point (N) "
          "|\n|---|---|---|---|---|---|---|---|---|---|---|\n";
    std::map<double, std::vector<double>> fx_at, dx_at;  // per scale, per Delta_y
    std::vector<double> scales{mainv.runs.front().c().solver.rate_scale};
    scales.insert(scales.end(), o.rate_study.begin(), o.rate_study.end());
    for (std::size_t si = 0; si < scales.size(); ++si) {
        const double scale = scales[si];
        for (const auto& row : kStudyTable1) {
            const Run* base = mainv.find("tear-x-dy" + std::to_string(row.dy_mm));
            if (!base) continue;
            // The main run, or this scale's run of it.
            const std::string key =
                si == 0 ? base->member->key : base->member->key + "/rate=" + num(scale, 10);
            const Member* m = a.plan.find(key);
            const MemberResult* r = a.result(key);
            if (!r) {
                table.pending.push_back(key);
                md << pending_row(num(scale, 3) + (si == 0 ? " (main runs)" : ""), 11);
                continue;
            }
            const TearXRow tx = tear_x_row(*m->loaded, r->curve);
            const double fx = std::fabs(tx.peak.force_N);
            const double rel = (fx - row.max_fx_N) / row.max_fx_N;
            fx_at[scale].push_back(fx);
            dx_at[scale].push_back(tx.peak.displacement_m * 1e3);
            table.rows.push_back(cells(
                scale, row.dy_mm, tx.dx_stage1_m * 1e3, tx.peak.displacement_m * 1e3, fx,
                row.dx_at_max_mm, row.max_fx_N, rel, tx.fx_first_N, r->summary.steps, r->wall_s));
            md << "| " << num(scale, 3) << (si == 0 ? " (main runs)" : "") << " | "
               << num(20 * scale, 3) << " | " << row.dy_mm << " | "
               << fixed(tx.dx_stage1_m * 1e3, 2) << " | " << fixed(row.dx_stage1_mm, 2) << " | "
               << fixed(tx.peak.displacement_m * 1e3, 2) << " | " << fixed(row.dx_at_max_mm, 2)
               << " | " << fixed(fx, 0) << " | " << row.max_fx_N << " | " << fixed(100 * rel, 1)
               << "% | " << fixed(tx.fx_first_N, 0) << " |\n";
        }
    }
    md << "\nThe last column is F_x at the tearing stage's first curve point, one curve "
          "interval after "
          "the supports start to move: mostly the body's inertial reaction to the drive's "
          "sudden velocity. "
          "Where it is a large part of max F_x, the peak is not a quasi-static strength.\n\n";
    std::ostringstream rs;
    for (const double scale : scales) {
        const auto& f = fx_at[scale];
        const auto& x = dx_at[scale];
        if (f.size() != 4) continue;
        md << "- rate scale " << num(scale, 3) << ": max F_x " << fixed(f[0], 0)
           << " N at Delta_y = 0 (study 827), "
           << "Delta_x at max " << fixed(x[0], 2)
           << " mm (study 3.36); pre-bending to 3 mm changes max F_x by "
           << fixed(100 * (f[3] - f[0]) / f[0], 1) << "% (study -16.7%).\n";
        rs << "rate scale " << num(scale, 3) << ", Delta_x at max " << fixed(x[0], 2) << " mm; ";
    }
    a.rate_summary = rs.str();
    a.rate_md = md.str();
    table.markdown = a.rate_md;
    a.tables.push_back(std::move(table));
}

// Thickness study: the through-thickness tearing cases again with a true 3D
// lattice through the thickness (spacing h in z too) instead of the layers.
void thickness_study(Analysis& a) {
    if (!a.plan.options.thickness_study) return;
    const VariantView& mainv = a.variants.front();
    Table table;
    table.name = "thickness-study";
    table.columns = split(
        "thickness,delta_y_mm,confined,max_fz_N,delta_z_at_max_mm,fz_at_20mm_N,no_crack_until_dz_"
        "mm,separation_dz_mm,separated,particles,bonds,steps,wall_s");
    std::ostringstream md;
    md << "| thickness | case | particles | max F_z (N) | Delta_z at max (mm) | F_z at "
          "Delta_z = 20 mm (N) "
          "| no crack until Delta_z (mm) | complete separation at Delta_z (mm) "
          "|\n|---|---|---|---|---|---|---|---|\n";
    const std::vector<std::string>& zn = kTearZCases;
    std::map<std::string, std::map<std::string, TearZRow>> rows;  // thickness -> case -> row
    for (const std::string thickness : {"layers", "lattice"}) {
        for (std::size_t k = 0; k < zn.size(); ++k) {
            const Run* base = mainv.find(zn[k]);
            if (!base) continue;
            const std::string key =
                thickness == "lattice" ? base->member->key + "/lattice" : base->member->key;
            const Member* m = a.plan.find(key);
            const MemberResult* r = a.result(key);
            const std::string first =
                thickness + (thickness == "layers" ? " (main runs)" : "") + " | " + zn[k];
            if (!r) {
                table.pending.push_back(key);
                md << pending_row(first, 8);
                continue;
            }
            const TearZRow zr = tear_z_row(*m->loaded, r->curve, r->summary);
            rows[thickness][zn[k]] = zr;
            const bool confined = zn[k] == "tear-z-confined";
            table.rows.push_back(cells(thickness, confined ? 0 : zn[k].back() - '0',
                                       confined ? 1 : 0, std::fabs(zr.peak.force_N),
                                       std::fabs(zr.peak.displacement_m) * 1e3, zr.fz_at_20mm_N,
                                       zr.no_crack_until_m * 1e3, zr.separation_m * 1e3,
                                       zr.separated ? 1 : 0, r->summary.particles, r->summary.bonds,
                                       r->summary.steps, r->wall_s));
            md << "| " << first << " | " << r->summary.particles << " | "
               << fixed(std::fabs(zr.peak.force_N), 0) << " | "
               << fixed(std::fabs(zr.peak.displacement_m) * 1e3, 2) << " | "
               << fixed(zr.fz_at_20mm_N, 1) << " | " << fixed(zr.no_crack_until_m * 1e3, 2) << " | "
               << (zr.separated ? fixed(zr.separation_m * 1e3, 2)
                                : "none by " + fixed(zr.separation_m * 1e3, 0))
               << " |\n";
        }
    }
    md << "\n";
    std::ostringstream ts;
    for (const auto& [thickness, by_case] : rows) {
        if (by_case.count("tear-z-dy0"))
            ts << thickness << ": first broken bond at Delta_z = "
               << fixed(by_case.at("tear-z-dy0").no_crack_until_m * 1e3, 2) << " mm (tear-z-dy0); ";
        if (by_case.size() != zn.size()) continue;
        bool rises = true;
        for (int dy = 1; dy < 4; ++dy)
            rises = rises && by_case.at("tear-z-dy" + std::to_string(dy)).fz_at_20mm_N >
                                 by_case.at("tear-z-dy" + std::to_string(dy - 1)).fz_at_20mm_N;
        const double unconf = std::fabs(by_case.at("tear-z-dy0").peak.force_N);
        const double conf = std::fabs(by_case.at("tear-z-confined").peak.force_N);
        md << "- " << thickness << ": F_z at Delta_z = 20 mm "
           << (rises ? "rises" : "does not rise") << " with Delta_y (study: rises); confinement "
           << (conf < unconf ? "lowers" : "raises") << " max F_z, " << fixed(unconf, 0) << " -> "
           << fixed(conf, 0) << " N (study: lowers).\n";
    }
    a.thickness_summary = ts.str();
    a.thickness_md = md.str();
    table.markdown = a.thickness_md;
    a.tables.push_back(std::move(table));
}

}  // namespace

std::string Table::csv() const {
    std::string out;
    for (std::size_t k = 0; k < columns.size(); ++k) out += (k ? "," : "") + columns[k];
    out += '\n';
    for (const auto& row : rows) {
        for (std::size_t k = 0; k < row.size(); ++k) out += (k ? "," : "") + row[k];
        out += '\n';
    }
    return out;
}

json Table::to_json() const {
    json jrows = json::array();
    for (const auto& row : rows) {
        json r = json::array();
        for (const auto& c : row) {
            char* end = nullptr;
            const double v = std::strtod(c.c_str(), &end);
            if (!c.empty() && *end == '\0')
                r.push_back(std::isfinite(v) ? json(v) : json(nullptr));
            else
                r.push_back(c);
        }
        jrows.push_back(std::move(r));
    }
    return {{"name", name},
            {"columns", columns},
            {"rows", std::move(jrows)},
            {"pending", pending},
            {"markdown", markdown}};
}

std::shared_ptr<const Analysis> analyse(const Plan& plan,
                                        const std::map<std::string, MemberResult>& results) {
    auto a = std::make_shared<Analysis>();
    a->plan = plan;
    for (const auto& [key, r] : results)
        if (plan.find(key)) a->results.emplace(key, r);
    if (plan.study == "sweep") {
        analyse_sweep(*a);
        return a;
    }
    for (const auto& name : a->plan.variants) {
        VariantView v;
        v.name = name;
        v.suffix = Plan::suffix(name);
        for (const auto& m : a->plan.members)
            if (m.variant == name && m.role == Role::study_case)
                v.runs.push_back({&m, a->result(m.key)});
        if (!v.runs.empty()) a->variants.push_back(std::move(v));
    }
    for (auto& v : a->variants) analyse_variant(*a, v);
    mixed_sweep(*a);
    rate_study(*a);
    thickness_study(*a);
    a->verdicts = compute_verdicts(a->variants);
    return a;
}

const std::vector<Table>& tables(const Analysis& a) { return a.tables; }

const Table* find_table(const Analysis& a, const std::string& name) {
    for (const auto& t : a.tables)
        if (t.name == name) return &t;
    return nullptr;
}

const std::vector<Verdict>& verdicts(const Analysis& a) { return a.verdicts; }

const std::map<std::string, MemberResult>& results(const Analysis& a) { return a.results; }

const json& validation(const Analysis& a, const std::string& variant) {
    for (const auto& v : a.variants)
        if (v.name == variant) return v.validation;
    static const json none = json::object();
    return none;
}

std::vector<std::pair<std::string, std::string>> files(const Analysis& a) {
    auto out = a.files;
    for (const auto& t : a.tables) {
        out.push_back({t.name + ".csv", t.csv()});
        if (t.name.rfind("table1", 0) == 0 || t.name.rfind("tear-z", 0) == 0)
            out.push_back({t.name + ".md", t.markdown});
    }
    for (const auto& v : a.variants)
        out.push_back({"validation" + v.suffix + ".json", v.validation.dump(2) + "\n"});
    return out;
}

}  // namespace peridyn::study
