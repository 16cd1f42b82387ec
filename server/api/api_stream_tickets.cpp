#include "api/api_stream_tickets.hpp"

#include "api/api_common.hpp"
#include "server.hpp"

namespace peridyn::server {

void register_stream_ticket_routes(Server& server) {
    // Bearer only: a ticket cannot buy another ticket, so one that leaks buys nothing more.
    server.router().add(
        http::verb::post, "/api/v1/stream-tickets", Access::user,
        [&](RequestContext& ctx) -> Reply {
            try {
                auto issued = server.stream_tickets().issue(ctx.token_sha256);
                auto res = json_response(
                    http::status::created,
                    {{"ticket", issued.ticket}, {"expires_in", issued.expires_in.count()}});
                res.set(http::field::cache_control, "no-store");
                return res;
            } catch (const StreamTickets::TooMany& e) {
                throw ProblemError(http::status::service_unavailable, e.what());
            }
        });
}

}  // namespace peridyn::server
