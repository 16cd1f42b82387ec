// Worker threads: each takes a claimed job, builds the core's Simulation and
// runs it, with an observer that stores progress, curve points and snapshots
// and publishes them. Solver threads are these and their OpenMP team, never
// the I/O threads.
#pragma once

#include <thread>
#include <vector>

#include "config.hpp"
#include "event_hub.hpp"
#include "job_queue.hpp"
#include "metrics.hpp"
#include "store.hpp"

namespace peridyn::server {

// The solver threads a new job gets: --threads, or the OpenMP default.
int solver_threads(const ServerConfig& config);

class JobWorkers {
public:
    JobWorkers(const ServerConfig& config, Store& store, EventHub& hub, JobQueue& queue,
               Metrics& metrics);
    ~JobWorkers();
    void start();
    // Call queue.stop() first; joins every worker.
    void join();

private:
    void work();
    void run_job(const JobRecord& job, RunningJob& running);

    const ServerConfig& config_;
    Store& store_;
    EventHub& hub_;
    JobQueue& queue_;
    Metrics& metrics_;
    std::vector<std::thread> threads_;
};

}  // namespace peridyn::server
