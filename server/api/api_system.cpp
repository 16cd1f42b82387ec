#include "api/api_system.hpp"

#include "api/api_common.hpp"
#include "server.hpp"

namespace peridyn::server {

using nlohmann::json;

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
                   return text_response(http::status::ok, server.metrics().render(gauges),
                                        "text/plain; version=0.0.4; charset=utf-8");
               });

    router.add(http::verb::get, "/api/v1/me", Access::user, [&](RequestContext& ctx) -> Reply {
        return json_response(http::status::ok, {{"name", ctx.caller().name}, {"admin", ctx.caller().admin}});
    });
}

}  // namespace peridyn::server
