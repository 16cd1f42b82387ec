// Member results kept apart from their runs: the observables as JSON, the
// summary read back.
#include "peridyn/study/study.hpp"

namespace peridyn::study {

using nlohmann::json;

bool needs_final_state(const Member& m) {
    const bool bending = m.case_name.rfind("scb-", 0) == 0;
    return m.role == Role::mixity ||
           (bending && (m.role == Role::study_case || m.role == Role::support_sweep));
}

json observables_to_json(const MemberResult& r) {
    json j = json::object();
    if (r.has_crack) {
        json points = json::array();
        for (const auto& p : r.crack.points) points.push_back({p.x_m, p.y_m, p.particles});
        j["crack"] = {{"points", points},
                      {"angle_at_start_deg", r.crack.angle_at_start_deg},
                      {"max_abs_x_m", r.crack.max_abs_x_m},
                      {"top_y_m", r.crack.top_y_m}};
    }
    if (r.has_mixity)
        j["mixity"] = {{"opening_m", r.mixity.opening_m},
                       {"sliding_m", r.mixity.sliding_m},
                       {"pairs", r.mixity.pairs}};
    return j;
}

void observables_from_json(const json& j, MemberResult& r) {
    if (j.contains("crack")) {
        const auto& c = j["crack"];
        r.has_crack = true;
        r.crack = {};
        for (const auto& p : c["points"])
            r.crack.points.push_back({p[0].get<double>(), p[1].get<double>(), p[2].get<int>()});
        r.crack.angle_at_start_deg = c["angle_at_start_deg"].get<double>();
        r.crack.max_abs_x_m = c["max_abs_x_m"].get<double>();
        r.crack.top_y_m = c["top_y_m"].get<double>();
    }
    if (j.contains("mixity")) {
        const auto& m = j["mixity"];
        r.has_mixity = true;
        r.mixity = {m["opening_m"].get<double>(), m["sliding_m"].get<double>(),
                    m["pairs"].get<int>()};
    }
}

RunSummary summary_from_json(const json& j) {
    RunSummary s;
    const std::string status = j.value("status", "failed");
    s.status = status == "succeeded"   ? RunSummary::Status::succeeded
               : status == "cancelled" ? RunSummary::Status::cancelled
                                       : RunSummary::Status::failed;
    s.error = j.value("error", "");
    s.particles = j.value("particles", std::int64_t{0});
    s.bonds = j.value("bonds", std::int64_t{0});
    s.broken_bonds = j.value("broken_bonds", std::int64_t{0});
    s.steps = j.value("steps", std::int64_t{0});
    s.dt = j.value("dt_s", 0.0);
    s.stable_dt = j.value("stable_dt_s", 0.0);
    s.wall_s = j.value("wall_s", 0.0);
    s.threads = j.value("threads", 1);
    s.integrator = j.value("integrator", "");
    s.solver = j.value("solver", "");
    s.thickness_treatment = j.value("thickness_treatment", "");
    if (j.contains("separated_stages"))
        s.separated_stages = j["separated_stages"].get<std::vector<int>>();
    return s;
}

}  // namespace peridyn::study
