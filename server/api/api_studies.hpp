// Routes under /api/v1/studies: submit a study (the reproduction or a sweep),
// list, get with its members, tables, report, verdicts, events, cancel.
#pragma once

namespace peridyn::server {
class Server;
void register_studies_routes(Server& server);
}  // namespace peridyn::server
