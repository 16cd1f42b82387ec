// The queue lives in the store (state 'queued'); this object wakes workers
// when work arrives, hands each claimed job to one worker, and keeps the
// cancel flags of the jobs running in this process.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "jobs/event_hub.hpp"
#include "store/store.hpp"

namespace peridyn::server {

struct RunningJob {
    explicit RunningJob(std::int64_t job_id) : id(job_id) {}
    const std::int64_t id;
    std::atomic<bool> cancel{false};       // by its owner or an admin
    std::atomic<bool> interrupted{false};  // by server shutdown: goes back to the queue
    std::atomic<double> steps_per_s{0};
};

class JobQueue {
public:
    // threads_per_new_job: the solver thread count a job keeps for all its
    // attempts, so that a resumed run computes what the first one would have.
    JobQueue(Store& store, EventHub& hub, int threads_per_new_job = 0,
             std::string executor = "thread")
        : store_(store),
          hub_(hub),
          threads_per_new_job_(threads_per_new_job),
          executor_(std::move(executor)) {}

    void notify();
    // Blocks until a job is claimed (it is then 'running' in the store) or stop().
    std::optional<std::pair<JobRecord, std::shared_ptr<RunningJob>>> next();
    void finished(std::int64_t job_id);

    // True when the job runs here; its solver stops at the next poll.
    bool cancel(std::int64_t job_id);
    // Wakes idle workers for good and asks running solvers to stop.
    void stop();
    bool stopping() const { return stopping_; }

    std::int64_t running_count() const;
    double steps_per_second() const;

private:
    Store& store_;
    EventHub& hub_;
    const int threads_per_new_job_;
    const std::string executor_;
    mutable std::mutex mutex_;
    std::condition_variable wake_;
    bool pending_ = true;  // something may be queued (true at start: leftovers)
    std::atomic<bool> stopping_{false};
    std::map<std::int64_t, std::shared_ptr<RunningJob>> running_;
};

}  // namespace peridyn::server
