// Health, metrics and the caller's identity.
#pragma once

namespace peridyn::server {
class Server;
void register_system_routes(Server& server);
}  // namespace peridyn::server
