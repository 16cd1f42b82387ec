// Stream tickets: what the page's EventSource opens an event stream with, in place of
// the bearer token it cannot send as a header (http/stream_tickets.hpp).
#pragma once

namespace peridyn::server {
class Server;
void register_stream_ticket_routes(Server& server);
}  // namespace peridyn::server
