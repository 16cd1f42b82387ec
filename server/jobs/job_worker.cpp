#include "jobs/job_worker.hpp"

#include <omp.h>

#include <iostream>

#include "jobs/job_folder.hpp"

namespace peridyn::server {

int solver_threads(const ServerConfig& config) {
    return config.threads_per_job > 0 ? config.threads_per_job : std::max(1, omp_get_max_threads());
}

JobWorkers::JobWorkers(const ServerConfig& config, Store& store, EventHub& hub, JobQueue& queue,
                       Metrics& metrics, Executor& executor)
    : config_(config),
      store_(store),
      hub_(hub),
      queue_(queue),
      metrics_(metrics),
      executor_(executor) {}

JobWorkers::~JobWorkers() { join(); }

void JobWorkers::start() {
    for (int i = 0; i < std::max(1, config_.workers); ++i)
        threads_.emplace_back([this] { work(); });
}

void JobWorkers::join() {
    for (auto& t : threads_) {
        if (t.joinable()) t.join();
    }
    threads_.clear();
}

void JobWorkers::work() {
    while (auto claimed = queue_.next()) {
        auto& [job, running] = *claimed;
        try {
            run_job(job, *running);
        } catch (const std::exception& e) {
            // The store itself failed; leave the job for the next start-up to re-queue.
            std::cerr << "peridynd: job " << job.id << ": " << e.what() << std::endl;
        }
        queue_.finished(job.id);
    }
}

void JobWorkers::run_job(const JobRecord& job, RunningJob& running) {
    std::cerr << "peridynd: job " << job.id << " (" << job.case_name << ") attempt " << job.attempt
              << " started on " << executor_.name() << ", " << job.ranks << " rank(s) x "
              << job.threads.value_or(solver_threads(config_)) << " solver thread(s)" << std::endl;
    JobReporter reporter(job.id, store_, hub_, metrics_, running, config_.progress_interval_s);
    JobOutcome outcome = executor_.run(job, running, reporter);
    if (outcome.kind == JobOutcome::Kind::requeue) {
        hub_.publish(store_.append_message(
            job.id, "attempt " + std::to_string(job.attempt) + ": " + outcome.requeue_reason));
        hub_.publish(store_.requeue(job.id, outcome.requeue_reason));
        std::cerr << "peridynd: job " << job.id << " re-queued: " << outcome.requeue_reason
                  << std::endl;
        return;
    }
    try {
        reporter.keep_final_state();
    } catch (const DiskFull& e) {
        outcome = JobOutcome::failed(e.what());
    }
    if (outcome.state == "failed" && outcome.error &&
        outcome.error->find("disk holding the store") == std::string::npos) {
        // A child that could not write its folder says so in its own words;
        // a disk below its floor is the likely cause, and the reason says so first.
        if (auto disk = store_.disk().check(); disk.full)
            outcome.error = disk.reason + "; the job failed: " + *outcome.error;
    }
    std::vector<StoredEvent> finished;
    try {
        finished = store_.finish_job(job.id, outcome.state, outcome.summary_json, outcome.error);
    } catch (const SqliteError& e) {
        if (!is_disk_full(e)) throw;
        // The reserve is released now, and the job's end fits in it.
        store_.disk().report_full("recording the end of job " + std::to_string(job.id), e.what());
        finished = store_.finish_job(job.id, outcome.state, outcome.summary_json, outcome.error);
    }
    hub_.publish(finished);
    metrics_.job_finished(outcome.state);
    if (const auto folder = job_folder(config_, job.id); std::filesystem::exists(folder)) {
        try {
            store_.set_folder_bytes(job.id, folder_bytes(folder));
        } catch (const SqliteError& e) {
            std::cerr << "peridynd: job " << job.id << ": folder size not recorded: " << e.what()
                      << std::endl;
        }
    }
    std::cerr << "peridynd: job " << job.id << " " << outcome.state
              << (outcome.error ? ": " + *outcome.error : "") << std::endl;
}

}  // namespace peridyn::server
