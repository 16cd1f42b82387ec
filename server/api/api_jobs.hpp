// Routes under /api/v1/jobs and the event streams: submit, list, get, cancel, re-run, delete.
#pragma once

namespace peridyn::server {
class Server;
void register_jobs_routes(Server& server);
}  // namespace peridyn::server
