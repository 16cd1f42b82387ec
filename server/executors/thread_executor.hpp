// --executor thread: the core's Simulation on the job worker's own thread and
// its OpenMP team, niced below the server's threads (Linux nice is per
// thread and inherited by the threads a thread creates).
#pragma once

#include "executors/executor.hpp"

namespace peridyn::server {

class ThreadExecutor final : public Executor {
public:
    explicit ThreadExecutor(const ExecutorServices& services) : services_(services) {}
    std::string name() const override { return "thread"; }
    int max_ranks() const override { return 1; }
    JobOutcome run(const JobRecord& job, RunningJob& running, JobReporter& reporter) override;

private:
    ExecutorServices services_;
};

// Lowers the calling thread's CPU priority by nice steps and, with idle, puts
// it under SCHED_IDLE (it runs only when no other thread wants the core).
// Linux: per thread, inherited by the threads it creates; elsewhere a no-op.
// Returns false when the system refused.
bool lower_thread_priority(int nice, bool idle = false);

}  // namespace peridyn::server
