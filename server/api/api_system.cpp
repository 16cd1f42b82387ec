#include "api/api_system.hpp"

#include "api/api_common.hpp"
#include "server.hpp"

namespace peridyn::server {

using nlohmann::json;

namespace {

// Per-user storage gauges, the database file and the disk's free space.
std::string storage_metrics(Store& store) {
    std::string out =
        "# HELP peridyn_user_stored_bytes Bytes a user's jobs and cases keep (database rows and "
        "job folders).\n# TYPE peridyn_user_stored_bytes gauge\n";
    std::string quota =
        "# HELP peridyn_user_quota_bytes A user's storage quota.\n"
        "# TYPE peridyn_user_quota_bytes gauge\n";
    for (const auto& u : store.user_usage()) {
        // User names are [A-Za-z0-9_.-]: nothing to escape in a label value.
        out += "peridyn_user_stored_bytes{user=\"" + u.name + "\"} " + std::to_string(u.total()) +
               "\n";
        if (u.quota_bytes)
            quota += "peridyn_user_quota_bytes{user=\"" + u.name + "\"} " +
                     std::to_string(*u.quota_bytes) + "\n";
    }
    const auto disk = store.disk().check();
    out += quota;
    out +=
        "# HELP peridyn_database_file_bytes The store's main file.\n"
        "# TYPE peridyn_database_file_bytes gauge\nperidyn_database_file_bytes " +
        std::to_string(store.file_bytes()) + "\n";
    out +=
        "# HELP peridyn_disk_free_bytes Free space on the store's file system.\n"
        "# TYPE peridyn_disk_free_bytes gauge\nperidyn_disk_free_bytes " +
        std::to_string(disk.free_bytes) + "\n";
    out +=
        "# HELP peridyn_disk_full 1 while new work is refused for want of disk space.\n"
        "# TYPE peridyn_disk_full gauge\nperidyn_disk_full " +
        std::string(disk.full ? "1" : "0") + "\n";
    return out;
}

}  // namespace

void register_system_routes(Server& server) {
    auto& router = server.router();

    router.add(http::verb::get, "/api/v1/health", Access::open, [&](RequestContext&) -> Reply {
        auto counts = server.store().job_counts();
        return json_response(http::status::ok,
                             {{"status", server.shutting_down() ? "stopping" : "ok"},
                              {"version", PERIDYN_VERSION},
                              {"schema_version", server.store().schema_version()},
                              {"queued", counts.queued},
                              {"running", counts.running},
                              {"workers", server.config().workers},
                              {"executor", server.executor().name()},
                              {"max_ranks", server.executor().max_ranks()}});
    });

    router.add(http::verb::get, "/metrics", Access::loopback_or_admin,
               [&](RequestContext&) -> Reply {
                   auto counts = server.store().job_counts();
                   Metrics::Gauges gauges;
                   gauges.queued = counts.queued;
                   gauges.running = server.queue().running_count();
                   gauges.steps_per_s = server.queue().steps_per_second();
                   gauges.open_connections = server.open_connections;
                   gauges.event_streams = server.open_event_streams;
                   gauges.jobs_by_executor =
                       server.store().job_counts_by_executor(server.executor().name());
                   std::string text = server.metrics().render(gauges);
                   text += storage_metrics(server.store());
                   return text_response(http::status::ok, std::move(text),
                                        "text/plain; version=0.0.4; charset=utf-8");
               });

    router.add(http::verb::get, "/api/v1/me", Access::user, [&](RequestContext& ctx) -> Reply {
        json me = {{"name", ctx.caller().name}, {"admin", ctx.caller().admin}};
        if (auto usage = server.store().user_usage(ctx.caller().id); !usage.empty())
            me["storage"] = user_usage_json(usage[0]);
        return json_response(http::status::ok, me);
    });
}

}  // namespace peridyn::server
