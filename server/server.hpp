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

#include "http/auth.hpp"
#include "config.hpp"
#include "jobs/event_hub.hpp"
#include "executors/executor.hpp"
#include "jobs/job_queue.hpp"
#include "metrics.hpp"
#include "http/response_cache.hpp"
#include "http/router.hpp"
#include "http/static_files.hpp"
#include "http/stream_tickets.hpp"
#include "store/store.hpp"
#include "jobs/study_service.hpp"

namespace peridyn::server {

class HttpListener;

class Server {
public:
    explicit Server(ServerConfig config);
    ~Server();

    // Binds, prints "peridynd listening on http://HOST:PORT", serves until a signal.
    int run();

    // One request. route_out names the matched route pattern, for metrics.
    Reply handle(const Request& request, bool peer_is_loopback, std::string& route_out);
    // Health is answered on the I/O thread that read it, so that it stays
    // prompt however many slower requests wait for a handler thread.
    static bool answers_on_io_thread(const Request& request);
    boost::asio::thread_pool& request_handlers() { return handlers_; }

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

    ServerConfig config_;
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
};

// Registers every route of the API on router (used by Server and by the
// test that checks proto/openapi.yaml against the routes).
void register_api_routes(Server& server);

}  // namespace peridyn::server
