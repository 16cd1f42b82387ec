#include "api/api_studies.hpp"

#include "api/api_common.hpp"
#include "server.hpp"

namespace peridyn::server {

using nlohmann::json;

namespace {

StudyRecord existing_study(Store& store, const RequestContext& ctx) {
    auto id = id_param(ctx, "id");
    auto study = store.get_study(id);
    if (!study) throw ProblemError{http::status::not_found, "no study " + std::to_string(id)};
    return *study;
}

}  // namespace

void register_studies_routes(Server& server) {
    auto& router = server.router();
    auto& store = server.store();
    auto& studies = server.studies();

    router.add(
        http::verb::post, "/api/v1/studies", Access::user, [&](RequestContext& ctx) -> Reply {
            require_storage(store, ctx.caller());
            const auto planned = studies.plan_request(parse_json_body(ctx));
            const auto study = studies.submit(ctx.caller(), planned);
            auto status = studies.status_json(study);
            auto res = json_response(http::status::accepted, {{"id", study.id},
                                                              {"state", status["state"]},
                                                              {"kind", study.kind},
                                                              {"members", status["members"].size()},
                                                              {"links", status["links"]}});
            res.set(http::field::location, "/api/v1/studies/" + std::to_string(study.id));
            return res;
        });

    router.add(http::verb::get, "/api/v1/studies", Access::user, [&](RequestContext& ctx) -> Reply {
        auto page = page_request(ctx);
        std::optional<std::int64_t> owner_id;
        if (auto owner = ctx.query_value("owner")) {
            auto user = store.user_by_name(*owner == "me" ? ctx.caller().name : *owner);
            if (!user)
                return json_response(http::status::ok, page_json(json::array(), page.limit, {}));
            owner_id = user->id;
        }
        auto list = store.list_studies(owner_id, page.before_id, page.limit);
        json items = json::array();
        for (const auto& s : list) {
            auto status = studies.status_json(s);
            status.erase("members");
            status.erase("request");
            items.push_back(std::move(status));
        }
        return json_response(
            http::status::ok,
            page_json(std::move(items), page.limit,
                      list.empty() ? std::nullopt : std::optional(list.back().id)));
    });

    router.add(
        http::verb::get, "/api/v1/studies/{id}", Access::user, [&](RequestContext& ctx) -> Reply {
            const auto study = existing_study(store, ctx);
            auto status = studies.status_json(study);
            const auto usage = store.study_usage(study.id);
            status["storage"] = {{"bytes", usage_json(usage)}, {"total_bytes", usage.total()}};
            return json_response(http::status::ok, status);
        });

    router.add(http::verb::get, "/api/v1/studies/{id}/tables", Access::user,
               [&](RequestContext& ctx) -> Reply {
                   auto analysis = studies.analysis(existing_study(store, ctx));
                   json items = json::array();
                   for (const auto& t : study::tables(*analysis)) items.push_back(t.to_json());
                   return json_response(http::status::ok, {{"items", items}});
               });

    router.add(
        http::verb::get, "/api/v1/studies/{id}/tables/{name}", Access::user,
        [&](RequestContext& ctx) -> Reply {
            auto study = existing_study(store, ctx);
            const auto format = ctx.query_value("format").value_or("json");
            if (format != "json" && format != "csv")
                throw ProblemError{http::status::bad_request,
                                   "bad format",
                                   {{"format", "must be json or csv, got `" + format + "`"}}};
            auto analysis = studies.analysis(study);
            const auto* table = study::find_table(*analysis, ctx.params.at("name"));
            if (!table) {
                std::string names;
                for (const auto& t : study::tables(*analysis))
                    names += (names.empty() ? "" : ", ") + t.name;
                throw ProblemError{http::status::not_found,
                                   "study " + std::to_string(study.id) + " has no table " +
                                       ctx.params.at("name") + "; it has " + names};
            }
            if (format == "csv")
                return text_response(http::status::ok, table->csv(), "text/csv; charset=utf-8");
            return json_response(http::status::ok, table->to_json());
        });

    router.add(
        http::verb::get, "/api/v1/studies/{id}/verdicts", Access::user,
        [&](RequestContext& ctx) -> Reply {
            auto study = existing_study(store, ctx);
            auto analysis = studies.analysis(study);
            const auto p = studies.plan(study);
            json items = json::array();
            for (const auto& v : study::verdicts(*analysis)) {
                json cells = json::array();
                for (std::size_t k = 0; k < v.per_variant.size(); ++k) {
                    const auto& c = v.per_variant[k];
                    cells.push_back({{"variant", k < p->variants.size() ? p->variants[k] : ""},
                                     {"shown", c.shown.empty() ? json(nullptr) : json(c.shown)},
                                     {"holds", c.shown.empty() ? json(nullptr) : json(c.holds)},
                                     {"note", c.note}});
                }
                items.push_back({{"conclusion", v.conclusion}, {"variants", cells}});
            }
            return json_response(http::status::ok, {{"items", items}});
        });

    router.add(http::verb::get, "/api/v1/studies/{id}/report", Access::user,
               [&](RequestContext& ctx) -> Reply {
                   auto study = existing_study(store, ctx);
                   auto analysis = studies.analysis(study);
                   study::RunInfo info;
                   for (const auto& [key, r] : study::results(*analysis)) info.runs_s += r.wall_s;
                   info.total_s = info.runs_s;
                   info.jobs = server.config().workers;
                   return text_response(http::status::ok, study::report(*analysis, info),
                                        "text/markdown; charset=utf-8");
               });

    router.add(http::verb::get, "/api/v1/studies/{id}/events", Access::user_or_stream_ticket,
               [&](RequestContext& ctx) -> Reply {
                   auto study = existing_study(store, ctx);
                   return EventStreamRequest{0, 0, study.id};
               });

    router.add(http::verb::post, "/api/v1/studies/{id}/cancel", Access::user,
               [&](RequestContext& ctx) -> Reply {
                   auto study = existing_study(store, ctx);
                   require_owner_or_admin(ctx, study.owner_id, "study " + std::to_string(study.id));
                   for (const auto job_id : store.cancel_study(study.id)) {
                       auto change = store.request_cancel(job_id);
                       server.hub().publish(change.events);
                       if (change.job && change.job->state == "running")
                           server.queue().cancel(job_id);
                   }
                   studies.touch(study.id);
                   auto status = studies.status_json(*store.get_study(study.id));
                   return json_response(
                       status["state"] == "cancelled" ? http::status::ok : http::status::accepted,
                       status);
               });
}

}  // namespace peridyn::server
