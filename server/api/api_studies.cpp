#include "api/api_studies.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <mutex>

#include "api/api_common.hpp"
#include "peridyn/study/plots.hpp"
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

// The study's figures as `peridyn reproduce` draws them (the same library call), in
// <db dir>/studies/<id>/figures/ beside the job folders, each image by its full path;
// drawn again only when more members have finished (a finished result does not change).
study::Figures draw_figures(const ServerConfig& config, std::int64_t study_id,
                            const study::Analysis& analysis) {
    static std::mutex mutex;
    static std::map<std::int64_t, std::pair<std::size_t, study::Figures>> drawn;  // by study
    std::lock_guard lock(mutex);
    const std::size_t finished = study::results(analysis).size();
    if (const auto it = drawn.find(study_id); it != drawn.end() && it->second.first == finished)
        return it->second.second;
    const std::filesystem::path db(config.db_path);
    const auto dir = (db.has_parent_path() ? db.parent_path() : std::filesystem::path(".")) /
                     "studies" / std::to_string(study_id) / "figures";
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
    auto figures = study::write_figures(analysis, dir, study::FigureInputs::write);
    for (auto& image : figures.images) image = (dir / image).string();
    drawn[study_id] = {finished, figures};
    return figures;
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
                   info.figures = "figures/";
                   return text_response(http::status::ok, study::report(*analysis, info),
                                        "text/markdown; charset=utf-8");
               });

    router.add(
        http::verb::get, "/api/v1/studies/{id}/figures/{name}", Access::user,
        [&](RequestContext& ctx) -> Reply {
            auto study = existing_study(store, ctx);
            const std::string& name = ctx.params.at("name");
            const auto figures = draw_figures(server.config(), study.id, *studies.analysis(study));
            const auto is_named = [&](const std::string& path) {
                return std::filesystem::path(path).filename() == name;
            };
            const auto image = std::find_if(figures.images.begin(), figures.images.end(), is_named);
            if (image == figures.images.end()) {
                std::string names;
                for (const auto& path : figures.images)
                    names += (names.empty() ? "" : ", ") +
                             std::filesystem::path(path).filename().string();
                throw ProblemError{http::status::not_found,
                                   "study " + std::to_string(study.id) + " has no figure " + name +
                                       (names.empty() ? " yet" : "; it has " + names)};
            }
            if (!figures.drawn)
                throw ProblemError{
                    http::status::service_unavailable,
                    "this server cannot draw the study's figures: " + figures.problem};
            std::ifstream in(*image, std::ios::binary);
            std::string png((std::istreambuf_iterator<char>(in)), {});
            if (!in.good() && !in.eof())
                throw ProblemError{http::status::internal_server_error, "cannot read " + *image};
            return text_response(http::status::ok, std::move(png), "image/png");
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
