// A parameter sweep of one case: its members, its table and its report.
#include <cmath>
#include <sstream>

#include "analysis.hpp"
#include "format.hpp"

namespace peridyn::study {

using nlohmann::json;
using namespace detail;

namespace {

std::string value_text(const json& v) { return v.is_string() ? v.get<std::string>() : v.dump(); }

// A CSV cell of a swept value: quoted when it holds a comma or a quote.
std::string csv_value(const json& v) {
    const std::string text = value_text(v);
    if (text.find_first_of(",\"\n") == std::string::npos) return text;
    std::string quoted = "\"";
    for (const char c : text) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
    return quoted + "\"";
}

}  // namespace

Plan plan_sweep(const json& base, const std::vector<SweepAxis>& axes, const CaseLimits& limits,
                std::vector<SweepIssue>& issues) {
    Plan plan;
    plan.study = "sweep";
    plan.base = base;
    plan.axes = axes;
    plan.variants = {"main"};
    if (!base.is_object()) {
        issues.push_back({SweepIssue::request, "/base_case", "must be a case document (object)"});
        return plan;
    }
    if (axes.empty())
        issues.push_back({SweepIssue::request, "/sweep", "must list at least one axis"});
    std::size_t count = 1;
    for (std::size_t k = 0; k < axes.size(); ++k) {
        const std::string at = "/sweep/" + std::to_string(k);
        json::json_pointer pointer;
        try {
            pointer = json::json_pointer(axes[k].path);
        } catch (const json::exception&) {
            issues.push_back({SweepIssue::request, at + "/path",
                              "must be a JSON pointer (\"/a/b/0\"), got \"" + axes[k].path + "\""});
            continue;
        }
        if (axes[k].path.empty() || !base.contains(pointer))
            issues.push_back({0, axes[k].path, "does not exist in the base case"});
        if (axes[k].values.empty())
            issues.push_back({SweepIssue::request, at + "/values", "must hold at least one value"});
        count *= std::max<std::size_t>(1, axes[k].values.size());
        if (count > kMaxSweepMembers) {
            issues.push_back({SweepIssue::request, "/sweep",
                              "the sweep has more than " + std::to_string(kMaxSweepMembers) +
                                  " members (the product of the axes' value counts)"});
            return plan;
        }
    }
    if (!issues.empty()) return plan;
    const std::string name = base.value("name", std::string("case"));
    for (std::size_t index = 0; index < count; ++index) {
        Member m;
        m.key = "sweep/" + std::to_string(index);
        m.role = Role::sweep_point;
        m.variant = "main";
        m.case_name = name;
        m.document = base;
        m.values = json::array();
        m.label = name;
        // Mixed radix, the first axis slowest.
        std::size_t rest = index, stride = count;
        for (const auto& axis : axes) {
            stride /= axis.values.size();
            const json& v = axis.values[rest / stride];
            rest %= stride;
            m.document[json::json_pointer(axis.path)] = v;
            m.values.push_back(v);
            m.label += " " + axis.path + "=" + value_text(v);
        }
        m.param = double(index);
        auto loaded = load_case(m.document, limits);
        if (!loaded.ok()) {
            for (const auto& e : loaded.errors) issues.push_back({index, e.path, e.message});
            continue;
        }
        m.loaded = std::make_shared<const Case>(std::move(*loaded.value));
        m.cost = double(loaded.size.bonds);
        m.particles = loaded.size.particles;
        plan.members.push_back(std::move(m));
    }
    return plan;
}

namespace detail {

// The sweep's one table: a row per member, its values and what its curve shows.
void analyse_sweep(Analysis& a) {
    Table t;
    t.name = "sweep";
    t.columns = {"member"};
    for (const auto& axis : a.plan.axes) t.columns.push_back(axis.path);
    std::vector<std::string> observables;
    if (!a.plan.members.empty())
        for (const auto& o : a.plan.members.front().loaded->outputs.observables)
            observables.push_back(o.name);
    for (const auto& o : observables) {
        t.columns.push_back(o + "_max_force_N");
        t.columns.push_back(o + "_displacement_at_max_m");
    }
    t.columns.insert(t.columns.end(), {"broken_bonds", "steps", "status"});
    std::ostringstream md;
    md << "|";
    for (const auto& c : t.columns) md << ' ' << c << " |";
    md << "\n|";
    for (std::size_t k = 0; k < t.columns.size(); ++k) md << "---|";
    md << "\n";
    for (const auto& m : a.plan.members) {
        const MemberResult* r = a.result(m.key);
        std::vector<std::string> row{cell(m.param)};
        std::vector<std::string> shown{cell(m.param)};
        for (const auto& v : m.values) {
            row.push_back(csv_value(v));
            shown.push_back(value_text(v));
        }
        if (!r) {
            t.pending.push_back(m.key);
            md << "| " << shown[0];
            for (std::size_t k = 1; k < shown.size(); ++k) md << " | " << shown[k];
            md << " | pending |";
            for (std::size_t k = shown.size() + 1; k < t.columns.size(); ++k) md << "  |";
            md << "\n";
            continue;
        }
        for (std::size_t o = 0; o < observables.size(); ++o) {
            const Peak p = peak_of(r->curve, o, -1);
            row.push_back(cell(std::fabs(p.force_N)));
            row.push_back(cell(p.displacement_m));
            shown.push_back(fixed(std::fabs(p.force_N), 1));
            shown.push_back(num(p.displacement_m, 4));
        }
        const std::string status = r->summary.to_json()["status"].get<std::string>();
        row.insert(row.end(), {cell(r->summary.broken_bonds), cell(r->summary.steps), status});
        shown.insert(shown.end(), {cell(r->summary.broken_bonds), cell(r->summary.steps), status});
        t.rows.push_back(row);
        md << "|";
        for (const auto& c : shown) md << ' ' << c << " |";
        md << "\n";
    }
    t.markdown = md.str();
    a.tables.push_back(std::move(t));
}

std::string sweep_report(const Analysis& a) {
    std::ostringstream md;
    const std::string name = a.plan.base.value("name", std::string("case"));
    md << "# peridyn sweep of " << name << "\n\n"
       << a.plan.members.size() << " runs of the case, one for each combination of:\n\n";
    for (const auto& axis : a.plan.axes) {
        md << "- `" << axis.path << "`:";
        for (std::size_t k = 0; k < axis.values.size(); ++k)
            md << (k ? ", " : " ") << value_text(axis.values[k]);
        md << "\n";
    }
    std::size_t done = 0;
    for (const auto& m : a.plan.members) done += a.result(m.key) ? 1 : 0;
    md << "\n" << done << " of " << a.plan.members.size() << " finished.\n\n";
    if (const Table* t = find_table(a, "sweep"))
        md << "## Results\n\nmax force: the largest |force| of each observable over the run, "
              "with the displacement where it occurs.\n\n"
           << t->markdown << "\n";
    return md.str();
}

}  // namespace detail

}  // namespace peridyn::study
