#include "metrics.hpp"

#include <sstream>

namespace peridyn::server {

namespace {
std::string escape_label(const std::string& v) {
    std::string out;
    for (char c : v) {
        if (c == '\\' || c == '"') out.push_back('\\');
        if (c == '\n') {
            out += "\\n";
            continue;
        }
        out.push_back(c);
    }
    return out;
}
}  // namespace

void Metrics::observe_request(const std::string& method, const std::string& route, unsigned status,
                              double seconds) {
    std::lock_guard lock(mutex_);
    ++requests_[{method, route, status}];
    auto& h = latency_[route];
    for (std::size_t i = 0; i < kBuckets.size(); ++i) {
        if (seconds <= kBuckets[i]) ++h.counts[i];
    }
    ++h.count;
    h.sum += seconds;
}

void Metrics::job_finished(const std::string& state) {
    std::lock_guard lock(mutex_);
    ++jobs_finished_[state];
}

std::string Metrics::render(const Gauges& g) const {
    std::ostringstream out;
    out << "# HELP peridyn_jobs_queued Jobs waiting for a worker.\n"
        << "# TYPE peridyn_jobs_queued gauge\nperidyn_jobs_queued " << g.queued << "\n"
        << "# HELP peridyn_jobs_running Jobs being solved now.\n"
        << "# TYPE peridyn_jobs_running gauge\nperidyn_jobs_running " << g.running << "\n"
        << "# HELP peridyn_steps_per_second Solver steps per second, summed over running jobs.\n"
        << "# TYPE peridyn_steps_per_second gauge\nperidyn_steps_per_second " << g.steps_per_s << "\n"
        << "# HELP peridyn_steps_total Solver steps completed since start.\n"
        << "# TYPE peridyn_steps_total counter\nperidyn_steps_total " << steps_total_.load() << "\n"
        << "# HELP peridyn_open_connections HTTP connections open now.\n"
        << "# TYPE peridyn_open_connections gauge\nperidyn_open_connections " << g.open_connections
        << "\n"
        << "# HELP peridyn_event_streams Server-Sent Event streams open now.\n"
        << "# TYPE peridyn_event_streams gauge\nperidyn_event_streams " << g.event_streams << "\n";
    out << "# HELP peridyn_jobs Jobs in the store, by executor (of the latest attempt; a job never "
           "started: the one that "
           "will run it) and state.\n"
        << "# TYPE peridyn_jobs gauge\n";
    for (const auto& [key, n] : g.jobs_by_executor) {
        out << "peridyn_jobs{executor=\"" << escape_label(key.first) << "\",state=\""
            << escape_label(key.second) << "\"} " << n << "\n";
    }
    std::lock_guard lock(mutex_);
    out << "# HELP peridyn_jobs_finished_total Jobs finished since start, by final state.\n"
        << "# TYPE peridyn_jobs_finished_total counter\n";
    for (const auto& [state, n] : jobs_finished_) {
        out << "peridyn_jobs_finished_total{state=\"" << state << "\"} " << n << "\n";
    }
    out << "# HELP peridyn_http_requests_total HTTP requests answered.\n"
        << "# TYPE peridyn_http_requests_total counter\n";
    for (const auto& [key, n] : requests_) {
        const auto& [method, route, status] = key;
        out << "peridyn_http_requests_total{method=\"" << method << "\",route=\""
            << escape_label(route) << "\",status=\"" << status << "\"} " << n << "\n";
    }
    out << "# HELP peridyn_http_request_duration_seconds Time to handle a request.\n"
        << "# TYPE peridyn_http_request_duration_seconds histogram\n";
    for (const auto& [route, h] : latency_) {
        auto label = escape_label(route);
        for (std::size_t i = 0; i < kBuckets.size(); ++i) {
            out << "peridyn_http_request_duration_seconds_bucket{route=\"" << label << "\",le=\""
                << kBuckets[i] << "\"} " << h.counts[i] << "\n";
        }
        out << "peridyn_http_request_duration_seconds_bucket{route=\"" << label
            << "\",le=\"+Inf\"} " << h.count << "\n"
            << "peridyn_http_request_duration_seconds_sum{route=\"" << label << "\"} " << h.sum
            << "\n"
            << "peridyn_http_request_duration_seconds_count{route=\"" << label << "\"} " << h.count
            << "\n";
    }
    return out.str();
}

}  // namespace peridyn::server
