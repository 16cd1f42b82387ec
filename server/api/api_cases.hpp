// Routes under /api/v1/cases: create (validated by the core), list, get, delete.
#pragma once

namespace peridyn::server {
class Server;
void register_cases_routes(Server& server);
}  // namespace peridyn::server
