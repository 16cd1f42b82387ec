// Results of a job: curve (JSON, CSV), damage snapshots (binary, JSON), VTU, summary.
#pragma once

namespace peridyn::server {
class Server;
void register_results_routes(Server& server);
}  // namespace peridyn::server
