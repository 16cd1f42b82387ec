// What the HTTP layer is given, and all it knows of the service behind it. As
// in Boost.Beast's advanced server example, where each session is handed the
// document root it serves, the listener, the sessions and the event streams
// are handed these pieces and never the assembled server: the request handler
// and the threads it runs on, the source of live events, the limits, the
// metrics and the counters. server.cpp implements the interfaces and wires
// the rest; the pieces outlive every connection.
#pragma once

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include <boost/asio/thread_pool.hpp>
#include <nlohmann/json.hpp>

#include "http/router.hpp"
#include "metrics.hpp"
#include "store/event_frame.hpp"
#include "store/store.hpp"

namespace peridyn::server {

// A connection's limits and time-outs (--max-header-bytes ... --heartbeat).
struct HttpLimits {
    std::size_t max_header_bytes = 0;
    std::size_t max_body_bytes = 0;
    std::chrono::steady_clock::duration read_timeout{};   // to receive one request
    std::chrono::steady_clock::duration idle_timeout{};   // between kept-alive requests
    std::chrono::steady_clock::duration write_timeout{};  // to send one response or event
    std::chrono::steady_clock::duration heartbeat{};      // SSE comment while nothing is sent
    int max_connections = 0;
    bool log_requests = false;
};

// Turns requests into replies.
class RequestHandler {
public:
    virtual ~RequestHandler() = default;
    // One request; every failure is answered as a problem, never thrown.
    // route_out names the matched route pattern, for metrics.
    virtual Reply handle(const Request& request, bool peer_is_loopback, std::string& route_out) = 0;
    // Whether the request is answered on the I/O thread that read it rather
    // than on a handler thread.
    virtual bool answers_on_io_thread(const Request& request) const = 0;
};

// What an event stream follows besides the store's event log.
class EventStreamSource {
public:
    // Ends the subscription when destroyed.
    class Subscription {
    public:
        virtual ~Subscription() = default;
    };
    // Runs on the publisher's thread: it must only post onto the stream's strand.
    using Callback = std::function<void(std::shared_ptr<const LiveEvent>)>;

    virtual ~EventStreamSource() = default;
    // Events as they are committed: topic is a job id, 0 for the job list, or
    // -id for a study's own notices.
    virtual std::unique_ptr<Subscription> subscribe(std::int64_t topic, Callback callback) = 0;
    // A study, its members, their jobs' states and progress (the body of
    // GET /api/v1/studies/{id}); throws std::exception when it cannot be built.
    virtual nlohmann::json study_status(const StudyRecord& study) = 0;
};

struct HttpServices {
    HttpLimits limits;
    RequestHandler& handler;
    boost::asio::thread_pool& handler_threads;  // handlers that wait for the store run here
    Store& store;                               // the event log a stream replays
    EventStreamSource& events;
    Metrics& metrics;
    std::atomic<std::int64_t>& open_connections;
    std::atomic<std::int64_t>& open_event_streams;
    const std::atomic<bool>& shutting_down;  // answers close their connection
};

}  // namespace peridyn::server
