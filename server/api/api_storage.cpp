#include "api/api_storage.hpp"

#include "api/api_common.hpp"
#include "server.hpp"

namespace peridyn::server {

using nlohmann::json;

namespace {

void require_admin(const RequestContext& ctx) {
    if (!ctx.caller().admin)
        throw ProblemError{http::status::forbidden,
                           "only an admin may do this; you are " + ctx.caller().name};
}

json disk_json(Store& store) {
    const auto disk = store.disk().check();
    return {{"free_bytes", disk.free_bytes},
            {"min_free_bytes", disk.min_free_bytes},
            {"full", disk.full},
            {"reason", disk.full ? json(disk.reason) : json(nullptr)}};
}

Reply pin(Server& server, RequestContext& ctx, bool pinned) {
    auto job = existing_job(server.store(), ctx);
    require_owner_or_admin(ctx, job.owner_id, "job " + std::to_string(job.id));
    if (!server.store().set_pinned(job.id, pinned))
        return problem(http::status::not_found, "no job " + std::to_string(job.id));
    return json_response(http::status::ok, job_json(*server.store().get_job(job.id)));
}

}  // namespace

void register_storage_routes(Server& server) {
    auto& router = server.router();
    auto& store = server.store();

    router.add(http::verb::post, "/api/v1/jobs/{id}/pin", Access::user,
               [&](RequestContext& ctx) -> Reply { return pin(server, ctx, true); });
    router.add(http::verb::post, "/api/v1/jobs/{id}/unpin", Access::user,
               [&](RequestContext& ctx) -> Reply { return pin(server, ctx, false); });

    router.add(
        http::verb::get, "/api/v1/admin/usage", Access::user, [&](RequestContext& ctx) -> Reply {
            require_admin(ctx);
            json users = json::array();
            for (const auto& u : store.user_usage()) users.push_back(user_usage_json(u));
            return json_response(http::status::ok, {{"users", users},
                                                    {"database_file_bytes", store.file_bytes()},
                                                    {"disk", disk_json(store)}});
        });

    router.add(
        http::verb::put, "/api/v1/admin/users/{name}/quota", Access::user,
        [&](RequestContext& ctx) -> Reply {
            require_admin(ctx);
            const std::string name = ctx.params.at("name");
            json body = parse_json_body(ctx);
            const json* bytes =
                body.is_object() && body.contains("quota_bytes") ? &body["quota_bytes"] : nullptr;
            if (!bytes || !(bytes->is_null() || (bytes->is_number_integer() && *bytes >= 0)) ||
                body.size() != 1) {
                throw ProblemError{http::status::unprocessable_entity,
                                   "bad quota",
                                   {{"/quota_bytes",
                                     "required, the only field: bytes (an integer "
                                     "of 0 or more) or null for no quota"}}};
            }
            std::optional<std::int64_t> quota;
            if (!bytes->is_null()) quota = bytes->get<std::int64_t>();
            if (!store.set_quota(name, quota))
                return problem(http::status::not_found, "no user " + name);
            auto usage = store.user_usage(store.user_by_name(name)->id);
            return json_response(http::status::ok, user_usage_json(usage.at(0)));
        });
}

}  // namespace peridyn::server
