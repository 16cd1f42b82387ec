// Worker threads: each takes a claimed job and hands it to the server's
// Executor (thread, process or slurm), which runs it and reports through a
// JobReporter; the worker stores how the attempt ended. Solver work never
// runs on the I/O threads.
#pragma once

#include <thread>
#include <vector>

#include "config.hpp"
#include "jobs/event_hub.hpp"
#include "executors/executor.hpp"
#include "jobs/job_queue.hpp"
#include "metrics.hpp"
#include "store/store.hpp"

namespace peridyn::server {

// The solver threads a new job gets: --threads, or the OpenMP default.
int solver_threads(const ServerConfig& config);

class JobWorkers {
public:
    JobWorkers(const ServerConfig& config, Store& store, EventHub& hub, JobQueue& queue,
               Metrics& metrics, Executor& executor);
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
    Executor& executor_;
    std::vector<std::thread> threads_;
};

}  // namespace peridyn::server
