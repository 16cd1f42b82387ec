// The service assembled: store, event hub, queue and workers, router, and the
// Asio I/O threads. Server::run() blocks until SIGTERM/SIGINT, then shuts
// down in order: stop accepting, interrupt running jobs (re-queued), close
// event streams, drain the I/O threads.
#pragma once

#include <atomic>
#include <boost/asio/io_context.hpp>
#include <boost/asio/thread_pool.hpp>
#include <memory>
#include <string>

#include "config.hpp"
#include "executors/executor.hpp"
#include "executors/slurm/slurm_config.hpp"
#include "http/auth.hpp"
#include "http/http_services.hpp"
#include "http/response_cache.hpp"
#include "http/router.hpp"
#include "http/static_files.hpp"
#include "http/stream_tickets.hpp"
#include "jobs/event_hub.hpp"
#include "jobs/job_queue.hpp"
#include "jobs/study_service.hpp"
#include "metrics.hpp"
#include "store/store.hpp"

namespace peridyn::server {

class HttpListener;

// The HTTP layer sees the server only as its RequestHandler and EventStreamSource.
class Server : private RequestHandler, private EventStreamSource {
public:
    // slurm: --executor slurm's settings (executors/slurm/slurm_config.hpp).
    explicit Server(ServerConfig config, SlurmConfig slurm = {});
    ~Server();

    // Binds, prints "peridynd listening on http://HOST:PORT", serves until a signal.
    int run();

    // One request. route_out names the matched route pattern, for metrics.
    Reply handle(const Request& request, bool peer_is_loopback, std::string& route_out) override;

    const ServerConfig& config() const { return config_; }
    Store& store() { return store_; }
    EventHub& hub() { return hub_; }
    JobQueue& queue() { return queue_; }
    StudyService& studies() { return studies_; }
    Metrics& metrics() { return metrics_; }
    ResponseCache& responses() { return responses_; }
    Executor& executor() { return *executor_; }
    Router& router() { return router_; }
    StreamTickets& stream_tickets() { return stream_tickets_; }
    boost::asio::io_context& io() { return io_; }
    bool shutting_down() const { return shutting_down_; }

    std::atomic<std::int64_t> open_connections{0};
    std::atomic<std::int64_t> open_event_streams{0};

private:
    Reply dispatch(const Request& request, bool peer_is_loopback, std::string& route_out);
    // Health is answered on the I/O thread that read it, so that it stays
    // prompt however many slower requests wait for a handler thread.
    bool answers_on_io_thread(const Request& request) const override;
    std::unique_ptr<EventStreamSource::Subscription> subscribe(std::int64_t topic,
                                                               Callback callback) override;
    nlohmann::json study_status(const StudyRecord& study) override;

    ServerConfig config_;
    SlurmConfig slurm_;
    Store store_;
    EventHub hub_;
    Metrics metrics_;
    ResponseCache responses_;
    std::unique_ptr<Executor> executor_;
    JobQueue queue_;
    StudyService studies_;
    Authenticator auth_;
    StreamTickets stream_tickets_;
    Router router_;
    StaticFiles static_files_;
    boost::asio::io_context io_;
    boost::asio::thread_pool handlers_;
    std::atomic<bool> shutting_down_{false};
    HttpServices http_;  // what the listener and its connections are given
};

// Registers every route of the API on router (used by Server and by the
// test that checks proto/openapi.yaml against the routes).
void register_api_routes(Server& server);

}  // namespace peridyn::server
