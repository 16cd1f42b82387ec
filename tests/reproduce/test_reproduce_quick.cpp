// Reads what the runs of `peridyn reproduce --quick` wrote (2.5 mm spacing, 3 layers;
// tests/reproduce/CMakeLists.txt) and checks the validation properties of the study that
// the model reproduces. Each run writes its own folder:
//   tear-x/     the in-plane tearing cases and the rate study (--rate-study 30000)
//   mode1/      scb-mode1 and its mixity run
//   tear-z/     tear-z-dy0 and its literal variant (--variants literal)
//   thickness/  tear-z-dy0 and tear-z-confined with --thickness-study, at --rate-scale 30000
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <initializer_list>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

namespace {

const std::string base = REPRODUCE_OUT;
const std::string tear_x = base + "/tear-x", mode1 = base + "/mode1", tear_z = base + "/tear-z",
                  thickness = base + "/thickness";

std::vector<std::map<std::string, std::string>> read_csv(const std::string& path) {
    std::ifstream in(path);
    EXPECT_TRUE(in) << path;
    std::string line;
    std::getline(in, line);
    std::vector<std::string> header;
    std::stringstream hs(line);
    for (std::string cell; std::getline(hs, cell, ',');) header.push_back(cell);
    std::vector<std::map<std::string, std::string>> rows;
    while (std::getline(in, line)) {
        std::stringstream ls(line);
        std::map<std::string, std::string> row;
        std::size_t k = 0;
        for (std::string cell; std::getline(ls, cell, ',') && k < header.size(); ++k)
            row[header[k]] = cell;
        rows.push_back(row);
    }
    return rows;
}

std::string read_text(const std::string& path) {
    std::ifstream in(path);
    EXPECT_TRUE(in) << path;
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

nlohmann::json validation() {
    std::ifstream in(mode1 + "/validation.json");
    return nlohmann::json::parse(in);
}

using Rows = std::vector<std::map<std::string, std::string>>;

// A study file's first rows are the main runs and must carry the main table's
// figures exactly: rows[k][col] == main[k][col] for every main row k.
void expect_main_rows(const Rows& rows, const Rows& main,
                      std::initializer_list<const char*> columns) {
    ASSERT_GE(rows.size(), main.size());
    for (std::size_t k = 0; k < main.size(); ++k)
        for (const char* col : columns)
            EXPECT_DOUBLE_EQ(std::stod(rows[k].at(col)), std::stod(main[k].at(col)))
                << col << ", row " << k;
}

TEST(ReproduceQuick, Table1HasTheDocumentedColumnsAndTheStudysRows) {
    const auto rows = read_csv(tear_x + "/table1.csv");
    ASSERT_EQ(rows.size(), 4u);
    for (const char* col : {"delta_y_mm", "delta_x_stage1_mm", "delta_x_at_max_mm", "max_fx_N",
                            "study_max_fx_N", "rel_diff"})
        EXPECT_TRUE(rows[0].count(col)) << col;
    const double study[] = {827, 811, 754, 689};
    for (int k = 0; k < 4; ++k) {
        EXPECT_DOUBLE_EQ(std::stod(rows[k].at("delta_y_mm")), k);
        EXPECT_DOUBLE_EQ(std::stod(rows[k].at("study_max_fx_N")), study[k]);
        const double fx = std::stod(rows[k].at("max_fx_N"));
        EXPECT_NEAR(std::stod(rows[k].at("rel_diff")), (fx - study[k]) / study[k], 1e-9);
    }
}

TEST(ReproduceQuick, RateStudyRepeatsTable1AtTheMainRateAndAddsTheOtherRate) {
    // The run asks for --rate-study 30000 beside the cases' own rate scale (3000).
    const auto rows = read_csv(tear_x + "/rate-study.csv");
    const auto table = read_csv(tear_x + "/table1.csv");
    ASSERT_EQ(rows.size(), 8u);
    ASSERT_EQ(table.size(), 4u);
    for (int k = 0; k < 8; ++k) {
        EXPECT_DOUBLE_EQ(std::stod(rows[k].at("rate_scale")), k < 4 ? 3000.0 : 30000.0);
        EXPECT_DOUBLE_EQ(std::stod(rows[k].at("delta_y_mm")), k % 4);
        EXPECT_GT(std::stod(rows[k].at("steps")), 0);
    }
    // The main rate's rows are the main runs, so they match Table 1 exactly.
    expect_main_rows(rows, table,
                     {"delta_x_stage1_mm", "delta_x_at_max_mm", "max_fx_N", "rel_diff"});
    // Ten times the rate is a separate run: about a tenth of the steps.
    for (int k = 0; k < 4; ++k) {
        const double ratio = std::stod(rows[k + 4].at("steps")) / std::stod(rows[k].at("steps"));
        EXPECT_NEAR(ratio, 0.1, 0.02) << "Delta_y = " << k;
    }
}

TEST(ReproduceQuick, ThicknessStudyRepeatsTheTearZRunsOnATrue3DLattice) {
    // The run asks for --thickness-study with tear-z-dy0 and tear-z-confined, every run at
    // --rate-scale 30000: which row is which, and how the rows relate, do not depend on the rate.
    const auto rows = read_csv(thickness + "/thickness-study.csv");
    const auto tearz = read_csv(thickness + "/tear-z.csv");
    ASSERT_EQ(rows.size(), 4u);
    ASSERT_EQ(tearz.size(), 2u);
    for (int k = 0; k < 4; ++k) {
        EXPECT_EQ(rows[k].at("thickness"), k < 2 ? "layers" : "lattice");
        EXPECT_EQ(rows[k].at("confined"), k % 2 ? "1" : "0");
        EXPECT_GT(std::stod(rows[k].at("max_fz_N")), 0);
    }
    // The layered rows are the main runs: the same figures as tear-z.csv.
    expect_main_rows(rows, tearz, {"max_fz_N", "delta_z_at_max_mm"});
    // Quick spacing 2.5 mm: 3 layers against 20 mm / 2.5 mm = 8 lattice planes, same in-plane
    // sites.
    const double ratio = std::stod(rows[2].at("particles")) / std::stod(rows[0].at("particles"));
    EXPECT_NEAR(ratio, 8.0 / 3.0, 1e-9);
}

TEST(ReproduceQuick, ModeISpecimenIsSymmetricAtTheNotchTip) {
    // The lattice and the mode-I loading are symmetric about x = 0, so the notch faces
    // open without sliding: sliding / opening vanishes to round-off, and so does the
    // kink angle the maximum tangential stress criterion derives from it.
    const auto v = validation();
    ASSERT_TRUE(v["mode1"].contains("notch_sliding_over_opening"));
    EXPECT_LT(std::fabs(v["mode1"]["notch_sliding_over_opening"].get<double>()), 1e-6);
    EXPECT_LT(v["mode1"]["mts_kink_angle_deg"].get<double>(), 1e-4);
    EXPECT_EQ(v["mode1"]["mixity_broken_bonds"].get<int>(), 0);  // measured before the crack starts
}

TEST(ReproduceQuick, PreBendingLowersTheInPlaneTearingStrength) {
    // The study's conclusion: max F_x falls as Delta_y grows.
    const auto rows = read_csv(tear_x + "/table1.csv");
    ASSERT_EQ(rows.size(), 4u);
    for (int k = 1; k < 4; ++k)
        EXPECT_LT(std::stod(rows[k].at("max_fx_N")), std::stod(rows[k - 1].at("max_fx_N")))
            << "Delta_y = " << k;
    // Stage 1 slides the rollers outward: Delta_x from stage 1 grows with Delta_y.
    for (int k = 1; k < 4; ++k)
        EXPECT_GT(std::stod(rows[k].at("delta_x_stage1_mm")),
                  std::stod(rows[k - 1].at("delta_x_stage1_mm")));
}

TEST(ReproduceQuick, ModeICrackRunsFromTheNotchTipToTheApexAlongTheCentreLine) {
    const auto v = validation();
    const double h = v["model"]["spacing_m"].get<double>() * 1e3;  // mm
    const auto& path = v["mode1"]["crack_path_mm"];
    ASSERT_GE(path.size(), 3u) << "no crack line above the notch tip";
    // It starts at the notch tip (y = 40 mm) ...
    EXPECT_LT(path[0][1].get<double>(), 40.0 + 3 * h);
    // ... stays within a band of 3 spacings about x = 0 ...
    for (const auto& p : path) EXPECT_LE(std::fabs(p[0].get<double>()), 3 * h) << "at y = " << p[1];
    // ... and reaches the loading zone (grip radius 2.5 h below the apex at 80 mm), give or take a
    // band.
    EXPECT_GE(v["mode1"]["crack_top_y_mm"].get<double>(), 80.0 - 2.5 * h - 2 * h);
}

TEST(ReproduceQuick, ModeIPeakIsNearTheLefmEstimateFromTheModelsOwnG0) {
    // K_Ic = sqrt(E G0) with the SCB factor Y = 6.1 is an estimate for a sharp crack in a
    // continuum; a horizon of 7.5 mm against a 40 mm ligament blunts the tip, so allow 30%.
    const auto v = validation();
    const double peak = v["mode1"]["peak_N"], lefm = v["mode1"]["lefm_peak_N"];
    EXPECT_GT(peak, 0);
    EXPECT_NEAR(peak / lefm, 1.0, 0.30) << "peak " << peak << " N, LEFM " << lefm << " N";
}

TEST(ReproduceQuick, QuasiStaticColumnsAreEmptyWhenTheRunsAreOff) {
    // The suite runs reproduce without --quasi-static (430 s for scb-mode1's implicit run alone
    // at this spacing): the columns exist and their cells are empty.
    const auto rows = read_csv(tear_x + "/table1.csv");
    ASSERT_EQ(rows.size(), 4u);
    for (const auto& r : rows) {
        ASSERT_TRUE(r.count("qs_max_fx_N")) << "Delta_y = " << r.at("delta_y_mm");
        EXPECT_TRUE(r.at("qs_max_fx_N").empty());
    }
    EXPECT_FALSE(validation()["mode1"].contains("quasi_static_peak_N"));
}

TEST(ReproduceQuick, ReportAndPlotsAreWritten) {
    // Each run writes its report, tables and plots: the sections of the studies it ran.
    for (const std::string& f :
         {tear_x + "/report.md", tear_x + "/rate-study.csv", tear_x + "/table1.md",
          thickness + "/report.md", thickness + "/thickness-study.csv", mode1 + "/report.md",
          mode1 + "/validation.json", mode1 + "/curves/scb-mode1.csv",
          mode1 + "/damage/scb-mode1-final.vtu"}) {
        std::ifstream in(f);
        EXPECT_TRUE(in.good()) << f;
    }
    EXPECT_NE(read_text(mode1 + "/report.md").find("LEFM"), std::string::npos);
    EXPECT_NE(read_text(tear_x + "/report.md").find("Loading-rate study"), std::string::npos);
    const std::string tz = read_text(thickness + "/report.md");
    EXPECT_NE(tz.find("thickness"), std::string::npos);
    EXPECT_NE(tz.find("Thickness study"), std::string::npos);
}

TEST(ReproduceQuick, ThroughThicknessTearingRunsToSeparationOr120mm) {
    // Every z case stops when no chain of intact bonds joins the supports, or at Delta_z = 120 mm;
    // the zones are never empty and ordered.
    // tear-z-dy0 and its literal variant at their own rates, tear-z-dy0 and tear-z-confined at
    // 10x the cases' rate.
    for (const std::string& file :
         {tear_z + "/tear-z.csv", tear_z + "/tear-z-literal.csv", thickness + "/tear-z.csv"}) {
        const auto rows = read_csv(file);
        ASSERT_FALSE(rows.empty()) << file;
        for (const auto& r : rows) {
            for (const char* col : {"max_fz_N", "delta_z_at_max_mm", "fz_at_20mm_N",
                                    "no_crack_until_dz_mm", "separation_dz_mm", "separated"})
                ASSERT_TRUE(r.count(col) && !r.at(col).empty()) << file << ": " << col;
            const double no_crack = std::stod(r.at("no_crack_until_dz_mm")),
                         sep = std::stod(r.at("separation_dz_mm"));
            EXPECT_GE(no_crack, 0) << file;
            EXPECT_LE(no_crack, sep) << file;
            EXPECT_LE(sep, 120.0 + 1e-6) << file;
            if (r.at("separated") == "0")
                EXPECT_NEAR(sep, 120.0, 0.05)
                    << file << ": a run that never separates ends at 120 mm";
            else
                EXPECT_EQ(r.at("separated"), "1") << file;
        }
    }
}

TEST(ReproduceQuick, LiteralVariantHasUnbondedLayersAndItsOwnTables) {
    // The run asks for --variants literal --variant-only tear-z-dy0.
    const auto main = read_csv(tear_z + "/tear-z.csv");
    const auto lit = read_csv(tear_z + "/tear-z-literal.csv");
    ASSERT_EQ(lit.size(), 1u);
    ASSERT_GE(main.size(), 1u);
    std::ifstream vin(tear_z + "/validation-literal.json");
    ASSERT_TRUE(vin.good());
    const auto v = nlohmann::json::parse(vin);
    EXPECT_TRUE(v.contains("tear-z-dy0"));
    // The literal run's summary records the layers' warning; the main run's has none.
    std::ifstream sl(tear_z + "/curves/literal/tear-z-dy0.summary.json"),
        sm(tear_z + "/curves/tear-z-dy0.summary.json");
    const auto jl = nlohmann::json::parse(sl), jm = nlohmann::json::parse(sm);
    ASSERT_EQ(jl.at("warnings").size(), 1u);
    EXPECT_EQ(jl["warnings"][0].at("path"), "/discretization/thickness/layer_spacing");
    EXPECT_TRUE(jm.at("warnings").empty());
    EXPECT_LT(jl.at("bonds").get<double>(),
              jm.at("bonds").get<double>());  // no bond between the layers
    // Unbonded sheets driven in z only bend out of their plane: bonds stretch at second order in
    // the out-of-plane slope, so the first bond breaks far later than in the bonded layers (quick
    // run measured 45 mm against 6 mm).
    EXPECT_GT(std::stod(lit[0].at("no_crack_until_dz_mm")),
              2 * std::stod(main[0].at("no_crack_until_dz_mm")));
    const std::string report = read_text(tear_z + "/report.md");
    EXPECT_NE(report.find("The study as written"), std::string::npos);
    EXPECT_NE(report.find("docs/model.md"), std::string::npos);
}

}  // namespace
