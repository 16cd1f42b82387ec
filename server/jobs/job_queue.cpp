#include "jobs/job_queue.hpp"

#include <chrono>

namespace peridyn::server {

void JobQueue::notify() {
    {
        std::lock_guard lock(mutex_);
        pending_ = true;
    }
    wake_.notify_one();
}

std::optional<std::pair<JobRecord, std::shared_ptr<RunningJob>>> JobQueue::next() {
    std::unique_lock lock(mutex_);
    while (!stopping_) {
        if (pending_) {
            pending_ = false;
            lock.unlock();
            std::vector<StoredEvent> events;
            auto job = store_.claim_next_job(events, threads_per_new_job_, executor_);
            hub_.publish(events);
            lock.lock();
            if (job) {
                // More may be waiting; let the next idle worker look too.
                pending_ = true;
                wake_.notify_one();
                if (stopping_) {
                    lock.unlock();
                    hub_.publish(store_.requeue(job->id, "server shutting down"));
                    return std::nullopt;
                }
                auto running = std::make_shared<RunningJob>(job->id);
                running_[job->id] = running;
                lock.unlock();
                // A cancel between the claim (the job is running in the store and its state
                // event is out) and the line above found no running job to flag; the store has it.
                if (auto now = store_.get_job(job->id); now && now->cancel_requested)
                    running->cancel = true;
                return std::make_pair(std::move(*job), running);
            }
        }
        // A periodic look as well, in case another process queued work.
        wake_.wait_for(lock, std::chrono::seconds(2), [&] { return pending_ || stopping_; });
        if (!pending_) pending_ = true;
    }
    return std::nullopt;
}

void JobQueue::finished(std::int64_t job_id) {
    std::lock_guard lock(mutex_);
    running_.erase(job_id);
}

bool JobQueue::cancel(std::int64_t job_id) {
    std::lock_guard lock(mutex_);
    auto it = running_.find(job_id);
    if (it == running_.end()) return false;
    it->second->cancel = true;
    return true;
}

void JobQueue::stop() {
    std::lock_guard lock(mutex_);
    stopping_ = true;
    for (auto& [id, job] : running_) job->interrupted = true;
    wake_.notify_all();
}

std::int64_t JobQueue::running_count() const {
    std::lock_guard lock(mutex_);
    return static_cast<std::int64_t>(running_.size());
}

double JobQueue::steps_per_second() const {
    std::lock_guard lock(mutex_);
    double sum = 0;
    for (const auto& [id, job] : running_) sum += job->steps_per_s;
    return sum;
}

}  // namespace peridyn::server
