// Storage: the admin's usage listing and quotas, pinning jobs against retention.
#pragma once

namespace peridyn::server {
class Server;
void register_storage_routes(Server& server);
}  // namespace peridyn::server
