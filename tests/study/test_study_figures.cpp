// The study's tables as rendered from their column descriptions, and its figures as
// the study library draws them for any caller (the command line, the server).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "peridyn/study/plots.hpp"
#include "peridyn/study/study.hpp"
#include "study_cases.hpp"

namespace {

using namespace peridyn;
using namespace peridyn::study;
namespace fs = std::filesystem;

std::size_t cells_of(const std::string& markdown_row) {
    std::size_t bars = 0;
    for (const char c : markdown_row) bars += c == '|';
    return bars - 1;
}

// Every markdown row of a table, pending or not, has as many cells as its header.
void expect_rectangular(const Table& t) {
    std::istringstream in(t.markdown);
    std::size_t columns = 0;
    for (std::string line; std::getline(in, line);) {
        if (line.rfind("|", 0) != 0) continue;
        if (columns == 0) columns = cells_of(line);
        EXPECT_EQ(cells_of(line), columns) << t.name << ": " << line;
    }
    EXPECT_GT(columns, 0u) << t.name;
}

TEST(StudyTables, PendingRowsHaveTheTablesColumns) {
    ReproduceOptions o;
    o.cases_dir = peridyn::test::study_cases_dir;
    o.quick = true;
    o.variants = {"literal"};
    o.rate_study = {30000};
    o.thickness_study = true;
    o.quasi_static = true;
    const auto a = analyse(plan_reproduce(o), {});
    for (const char* name :
         {"table1", "tear-z", "table1-literal", "mixed-sweep", "rate-study", "thickness-study"}) {
        const Table* t = find_table(*a, name);
        ASSERT_NE(t, nullptr) << name;
        EXPECT_TRUE(t->rows.empty()) << name;
        EXPECT_FALSE(t->pending.empty()) << name;
        expect_rectangular(*t);
    }
}

// A result for scb-mode1 with a rising then falling apex force, as a run would give.
MemberResult bending_result(const Member& m) {
    MemberResult r;
    const std::size_t n = m.loaded->outputs.observables.size();
    for (int k = 0; k <= 20; ++k) {
        CurvePoint p;
        p.step = 100 * k;
        p.displacement_m.assign(n, -1e-4 * k);
        p.force_N.assign(n, -300 * std::sin(3.14159 * k / 20));
        r.curve.push_back(p);
    }
    r.summary.particles = 100;
    r.has_crack = true;
    return r;
}

TEST(StudyFigures, ACallerWithoutFilesGetsTheSameScriptFromTheAnalysis) {
    ReproduceOptions o;
    o.cases_dir = peridyn::test::study_cases_dir;
    o.quick = true;
    o.only = {"scb-mode1", "tear-x-dy0"};
    const Plan plan = plan_reproduce(o);
    const Member* mode1 = plan.find("main/scb-mode1");
    ASSERT_NE(mode1, nullptr);
    // tear-x-dy0 has not finished: its figure is left out.
    const auto a = analyse(plan, {{mode1->key, bending_result(*mode1)}});
    const fs::path dir =
        fs::temp_directory_path() / ("peridyn-figures-" + std::to_string(::getpid()));
    fs::remove_all(dir);
    const Figures f = write_figures(*a, dir, FigureInputs::write);
    EXPECT_EQ(f.images, std::vector<std::string>{"mode1-mixed.png"});
    ASSERT_TRUE(fs::exists(dir / mode1->curve_file)) << "the curve the script reads";
    EXPECT_TRUE(fs::exists(dir / "table1.csv"));
    std::ifstream gp(dir / "plots.gp");
    const std::string script((std::istreambuf_iterator<char>(gp)), {});
    EXPECT_EQ(script, plot_script(*a, dir));
    EXPECT_NE(script.find("set output 'mode1-mixed.png'"), std::string::npos) << script;
    EXPECT_NE(script.find("'curves/scb-mode1.csv'"), std::string::npos) << script;
    EXPECT_EQ(script.find("tear-x"), std::string::npos) << "no finished in-plane tearing run";
    EXPECT_EQ(script.find(".xyd"), std::string::npos) << "no damage map was written";
    // The report links the figures beside it, or in the folder its reader serves them from.
    EXPECT_NE(report(*a, {}).find("](mode1-mixed.png)"), std::string::npos);
    RunInfo served;
    served.figures = "figures/";
    EXPECT_NE(report(*a, served).find("](figures/mode1-mixed.png)"), std::string::npos);
    if (std::system("command -v gnuplot >/dev/null 2>&1") == 0) {
        EXPECT_TRUE(f.drawn) << f.problem;
        std::ifstream png(dir / "mode1-mixed.png", std::ios::binary);
        char magic[4] = {};
        png.read(magic, 4);
        EXPECT_EQ(std::string(magic + 1, 3), "PNG");
    } else {
        EXPECT_FALSE(f.drawn);
        EXPECT_EQ(f.problem, "gnuplot is not on PATH");
    }
    fs::remove_all(dir);
}

}  // namespace
