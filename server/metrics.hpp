// Prometheus text exposition: request counts and latencies per route, job
// throughput. Counters are updated from I/O and worker threads.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <tuple>
#include <utility>

namespace peridyn::server {

class Metrics {
public:
    void observe_request(const std::string& method, const std::string& route, unsigned status,
                         double seconds);
    void add_steps(std::int64_t steps) { steps_total_ += steps; }
    void job_finished(const std::string& state);

    struct Gauges {
        std::int64_t queued = 0;
        std::int64_t running = 0;
        double steps_per_s = 0;
        std::int64_t open_connections = 0;
        std::int64_t event_streams = 0;
        // Jobs in the store per (executor, state).
        std::map<std::pair<std::string, std::string>, std::int64_t> jobs_by_executor;
    };
    std::string render(const Gauges& gauges) const;

private:
    static constexpr std::array<double, 12> kBuckets{0.001, 0.0025, 0.005, 0.01, 0.025, 0.05,
                                                     0.1,   0.25,   0.5,   1,    2.5,   10};
    struct Histogram {
        std::array<std::uint64_t, kBuckets.size()> counts{};
        std::uint64_t count = 0;
        double sum = 0;
    };
    mutable std::mutex mutex_;
    std::map<std::tuple<std::string, std::string, unsigned>, std::uint64_t> requests_;
    std::map<std::string, Histogram> latency_;  // by route
    std::map<std::string, std::uint64_t> jobs_finished_;
    std::atomic<std::int64_t> steps_total_{0};
};

}  // namespace peridyn::server
