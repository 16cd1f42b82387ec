#include "server.hpp"

#include <chrono>
#include <condition_variable>
#include <future>
#include <iostream>
#include <mutex>
#include <thread>

#include <boost/asio/signal_set.hpp>

#include "api/api_cases.hpp"
#include "api/api_jobs.hpp"
#include "api/api_results.hpp"
#include "api/api_stream_tickets.hpp"
#include "api/api_storage.hpp"
#include "api/api_studies.hpp"
#include "api/api_system.hpp"
#include "http/http_listener.hpp"
#include "jobs/job_worker.hpp"
#include "jobs/retention.hpp"

namespace peridyn::server {

namespace net = boost::asio;

void register_api_routes(Server& server) {
    register_system_routes(server);
    register_cases_routes(server);
    register_jobs_routes(server);
    register_results_routes(server);
    register_studies_routes(server);
    register_stream_ticket_routes(server);
    register_storage_routes(server);
}

namespace {

HttpLimits http_limits(const ServerConfig& config) {
    HttpLimits limits;
    limits.max_header_bytes = config.max_header_bytes;
    limits.max_body_bytes = config.max_body_bytes;
    limits.read_timeout = duration_of_seconds(config.read_timeout_s);
    limits.idle_timeout = duration_of_seconds(config.idle_timeout_s);
    limits.write_timeout = duration_of_seconds(config.write_timeout_s);
    limits.heartbeat = duration_of_seconds(config.heartbeat_s);
    limits.max_connections = config.max_connections;
    limits.log_requests = config.log_requests;
    return limits;
}

// An event stream's hold on the hub.
class HubSubscription final : public EventStreamSource::Subscription {
public:
    explicit HubSubscription(std::unique_ptr<EventHub::Subscription> held)
        : held_(std::move(held)) {}

private:
    std::unique_ptr<EventHub::Subscription> held_;
};

}  // namespace

Server::Server(ServerConfig config, SlurmConfig slurm)
    : config_(std::move(config)),
      slurm_(std::move(slurm)),
      store_(config_.db_path, config_.io_threads + config_.handler_threads + config_.workers + 2),
      executor_(make_executor(ExecutorServices{config_, slurm_, store_, hub_, metrics_})),
      queue_(store_, hub_, solver_threads(config_), executor_->name()),
      studies_(config_, store_, hub_, queue_),
      auth_(store_),
      static_files_(config_.web_dir),
      io_(std::max(1, config_.io_threads)),
      handlers_(static_cast<std::size_t>(std::max(1, config_.handler_threads))),
      http_{.limits = http_limits(config_),
            .handler = *this,
            .handler_threads = handlers_,
            .store = store_,
            .events = *this,
            .metrics = metrics_,
            .open_connections = open_connections,
            .open_event_streams = open_event_streams,
            .shutting_down = shutting_down_} {
    store_.watch_disk(config_.min_free_mb << 20, config_.disk_reserve_mb << 20);
    register_api_routes(*this);
}

Server::~Server() = default;

Reply Server::handle(const Request& request, bool peer_is_loopback, std::string& route_out) {
    try {
        return dispatch(request, peer_is_loopback, route_out);
    } catch (const ProblemError& e) {
        return problem(e.status, e.detail, e.errors);
    } catch (const nlohmann::json::exception& e) {
        return problem(http::status::bad_request, std::string("bad JSON: ") + e.what(), {{"", e.what()}});
    } catch (const SqliteError& e) {
        if (is_disk_full(e)) {
            auto status = store_.disk().check();
            return problem(
                http::status::insufficient_storage,
                store_.disk().report_full("a write of " + std::string(request.method_string()) +
                                              " " + loggable_target(request.target()),
                                          e.what()) +
                    "; reads go on, new work is refused until space is freed",
                {{"disk", std::to_string(status.free_bytes) + " bytes free"}});
        }
        std::cerr << "peridynd: store: " << e.what() << std::endl;
        auto res = problem(http::status::service_unavailable, "the store is busy; retry shortly");
        res.set(http::field::retry_after, "1");
        return res;
    } catch (const std::exception& e) {
        std::cerr << "peridynd: " << request.method_string() << " " << loggable_target(request.target()) << ": " << e.what()
                  << std::endl;
        return problem(http::status::internal_server_error, e.what());
    }
}

bool Server::answers_on_io_thread(const Request& request) const {
    std::string_view target = request.target();
    target = target.substr(0, target.find('?'));
    return request.method() == http::verb::get && target == "/api/v1/health";
}

std::unique_ptr<EventStreamSource::Subscription> Server::subscribe(std::int64_t topic,
                                                                   Callback callback) {
    return std::make_unique<HubSubscription>(hub_.subscribe(topic, std::move(callback)));
}

nlohmann::json Server::study_status(const StudyRecord& study) {
    return studies_.status_json(study);
}

Reply Server::dispatch(const Request& request, bool peer_is_loopback, std::string& route_out) {
    route_out = "(none)";
    std::string_view target = request.target();
    if (target.empty() || target.front() != '/') {
        return problem(http::status::bad_request, "the request target must be an absolute path");
    }
    auto question = target.find('?');
    auto raw_path = target.substr(0, question);
    auto raw_query = question == std::string_view::npos ? std::string_view() : target.substr(question + 1);
    auto path = percent_decode(raw_path, false);
    auto query = parse_query(raw_query);
    if (!path) {
        return problem(http::status::bad_request, "malformed percent-encoding in the path",
                       {{"path", "bad %-escape or encoded NUL"}});
    }
    if (!query) {
        return problem(http::status::bad_request, "malformed query string", {{"query", "bad %-escape or encoded NUL"}});
    }

    RequestContext ctx{request, *path, std::move(*query), {}, std::nullopt, {}, peer_is_loopback};
    bool api = path->starts_with("/api/") || *path == "/api" || *path == "/metrics";
    auto match = router_.match(request.method(), *path);
    if (!match.route) {
        if (!match.allowed.empty()) {
            std::string allow;
            for (auto verb : match.allowed) allow += (allow.empty() ? "" : ", ") + std::string(http::to_string(verb));
            auto res = problem(http::status::method_not_allowed,
                               std::string(request.method_string()) + " is not allowed here; use " + allow);
            res.set(http::field::allow, allow);
            return res;
        }
        if (api) return problem(http::status::not_found, "no route " + *path);
        if (request.method() != http::verb::get && request.method() != http::verb::head) {
            return problem(http::status::method_not_allowed, "static files answer GET only");
        }
        route_out = "(static)";
        return static_files_.serve(raw_path);
    }
    const Route& route = *match.route;
    route_out = route.pattern;
    ctx.params = std::move(match.params);

    if (route.access != Access::open && !(route.access == Access::loopback_or_admin && peer_is_loopback)) {
        std::optional<std::string> token_sha256;
        auto header = request.find(http::field::authorization);
        if (header != request.end()) {
            auto token = bearer_token(header->value());
            if (!token) {
                auto res = problem(http::status::unauthorized, "malformed Authorization header",
                                   {{"Authorization", "expected `Bearer <token>`"}});
                res.set(http::field::www_authenticate, "Bearer");
                return res;
            }
            token_sha256 = sha256_hex(*token);
        } else if (route.access == Access::user_or_stream_ticket) {
            // A token in a URL ends up in proxies' access logs: refused, not just discouraged.
            if (ctx.query_value("access_token")) {
                auto res = problem(http::status::unauthorized,
                                   "?access_token= is not accepted: a token in a URL ends up in "
                                   "access logs; send `Authorization: Bearer <token>`, or POST "
                                   "/api/v1/stream-tickets and open the stream with ?ticket=",
                                   {{"access_token", "not accepted"}});
                res.set(http::field::www_authenticate, "Bearer");
                return res;
            }
            if (auto ticket = ctx.query_value("ticket")) {
                token_sha256 = stream_tickets_.redeem(*ticket);
                if (!token_sha256) {
                    auto res = problem(http::status::unauthorized,
                                       "unknown, spent or expired stream ticket; POST "
                                       "/api/v1/stream-tickets for a new one",
                                       {{"ticket", "not valid"}});
                    res.set(http::field::www_authenticate, "Bearer");
                    return res;
                }
            }
        }
        if (!token_sha256) {
            auto res = problem(http::status::unauthorized,
                               "this route needs `Authorization: Bearer <token>`; create one with "
                               "`peridynd token add NAME`",
                               {{"Authorization", "missing"}});
            res.set(http::field::www_authenticate, "Bearer");
            return res;
        }
        ctx.user = auth_.authenticate_sha256(*token_sha256);
        ctx.token_sha256 = *token_sha256;
        if (!ctx.user) {
            auto res = problem(http::status::unauthorized, "unknown or revoked token",
                               {{"Authorization", "token not recognised"}});
            res.set(http::field::www_authenticate, "Bearer error=\"invalid_token\"");
            return res;
        }
        if (route.access == Access::loopback_or_admin && !ctx.user->admin) {
            return problem(http::status::forbidden, "from outside loopback this route is for admins");
        }
    }
    return route.handler(ctx);
}

int Server::run() {
    auto requeued = store_.requeue_interrupted(config_.max_attempts);
    hub_.publish(requeued);
    for (const auto& e : requeued) {
        if (e.topic != 0) std::cerr << "peridynd: job " << e.topic << ": " << e.data << std::endl;
    }

    auto listener =
        std::make_shared<HttpListener>(io_, parse_listen_address(config_.listen), http_);
    auto local = listener->local_endpoint();
    std::string host = local.address().is_v6() ? "[" + local.address().to_string() + "]" : local.address().to_string();
    std::cout << "peridynd listening on http://" << host << ":" << local.port() << std::endl;
    std::cerr << "peridynd: store " << config_.db_path << " (schema " << store_.schema_version()
              << "), " << config_.workers << " worker(s) x "
              << (config_.threads_per_job > 0 ? std::to_string(config_.threads_per_job)
                                              : std::string("default"))
              << " solver thread(s) on the " << executor_->name() << " executor (at most "
              << executor_->max_ranks() << " rank(s) a job), checkpoints every "
              << config_.checkpoint_interval_s << " s (0: off)"
              << (config_.web_dir.empty() ? "" : ", web " + config_.web_dir) << std::endl;
    listener->run();
    studies_.start();

    JobWorkers workers(config_, store_, hub_, queue_, metrics_, *executor_);
    workers.start();

    // Retention (--retain-snapshots-days): a pass at start-up, then every --retention-interval.
    std::mutex retention_mutex;
    std::condition_variable retention_cv;
    bool retention_stop = false;
    std::thread retention;
    if (config_.retain_snapshots_days >= 0) {
        retention = std::thread([&] {
            std::unique_lock lock(retention_mutex);
            while (!retention_stop) {
                lock.unlock();
                try {
                    const auto report =
                        prune_finished_jobs(store_, config_,
                                            days_before(std::chrono::system_clock::now(),
                                                        config_.retain_snapshots_days));
                    if (report.jobs > 0)
                        std::cerr << "peridynd: retention pruned " << report.jobs
                                  << " job(s): " << report.database_bytes_dropped
                                  << " bytes of rows, " << report.folder_bytes_dropped
                                  << " bytes of folders; database file " << report.file_bytes_before
                                  << " -> " << report.file_bytes_after << " bytes" << std::endl;
                } catch (const std::exception& e) {
                    std::cerr << "peridynd: retention pass failed (the next one tries again): "
                              << e.what() << std::endl;
                }
                lock.lock();
                retention_cv.wait_for(lock, duration_of_seconds(config_.retention_interval_s),
                                      [&] { return retention_stop; });
            }
        });
    }

    std::promise<int> stop_signal;
    net::signal_set signals(io_, SIGINT, SIGTERM);
    signals.async_wait([&](boost::system::error_code ec, int signal) {
        if (!ec) stop_signal.set_value(signal);
    });

    std::vector<std::thread> io_threads;
    for (int i = 0; i < std::max(1, config_.io_threads); ++i) io_threads.emplace_back([this] { io_.run(); });

    int signal = stop_signal.get_future().get();
    std::cerr << "peridynd: signal " << signal << ": stopping" << std::endl;
    shutting_down_ = true;
    {
        std::lock_guard lock(retention_mutex);
        retention_stop = true;
    }
    retention_cv.notify_all();
    if (retention.joinable()) retention.join();
    listener->stop();
    queue_.stop();   // running solvers stop at their next poll ...
    workers.join();  // ... and their jobs go back to the queue
    studies_.stop();
    hub_.broadcast_shutdown();
    // Let streams send their last frame and in-flight responses finish.
    auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(3);
    while (open_event_streams > 0 && std::chrono::steady_clock::now() < deadline) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    handlers_.join();
    io_.stop();
    for (auto& t : io_threads) t.join();
    std::cerr << "peridynd: stopped" << std::endl;
    return 0;
}

}  // namespace peridyn::server
