// Where a claimed job runs. The job workers hand each claimed job to the one
// Executor chosen at start-up (--executor thread|process|slurm); it runs the
// attempt to its end on the calling worker thread, feeds what the run reports
// into the JobReporter, and says how the attempt ended. The worker stores that
// end (finish or re-queue), so every back end changes the store the same way.
//
// Back ends:
//   thread   the core's Simulation on the worker thread (thread_executor.cpp)
//   process  a child `peridyn run` (under `mpirun -np N` for N ranks) in the
//            job's folder, followed through its events file (process_executor.cpp)
//   slurm    the same child under sbatch/srun, followed through the same folder
// The out-of-process protocol (job folder layout, events file) is in
// job_folder.hpp and docs/executors.md.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "config.hpp"
#include "jobs/event_hub.hpp"
#include "jobs/job_queue.hpp"
#include "jobs/job_reporter.hpp"
#include "metrics.hpp"
#include "store/store.hpp"

namespace peridyn::server {

struct SlurmConfig;  // executors/slurm/slurm_config.hpp

// How one attempt ended.
struct JobOutcome {
    enum class Kind {
        finished,  // state is final: succeeded, failed or cancelled
        requeue,   // back to the queue (shutdown, a lost node, a killed child with attempts left)
    } kind = Kind::finished;
    std::string state = "failed";
    std::optional<std::string> summary_json;  // the run's summary, when it produced one
    std::optional<std::string> error;         // why it failed (stored, shown on the page)
    std::string requeue_reason;               // shown in the job's state event

    static JobOutcome failed(std::string why) {
        JobOutcome o;
        o.error = std::move(why);
        return o;
    }
    static JobOutcome requeued(std::string why) {
        JobOutcome o;
        o.kind = Kind::requeue;
        o.requeue_reason = std::move(why);
        return o;
    }
};

// What a back end may use.
struct ExecutorServices {
    const ServerConfig& config;
    const SlurmConfig& slurm;  // --slurm-*, for --executor slurm
    Store& store;
    EventHub& hub;
    Metrics& metrics;
};

class Executor {
public:
    virtual ~Executor() = default;
    // The name stored in jobs.executor and shown by the API ("thread", ...).
    virtual std::string name() const = 0;
    // The most MPI ranks a job may ask for (/parallel/ranks); a case asking
    // more is refused at submission.
    virtual int max_ranks() const = 0;
    // Runs one attempt of a claimed job (state 'running' in the store) and
    // returns how it ended. running.cancel / running.interrupted ask it to
    // stop (the owner's cancel / server shutdown); it must return soon after.
    // Throws only when the store itself fails.
    virtual JobOutcome run(const JobRecord& job, RunningJob& running, JobReporter& reporter) = 0;
};

// --executor's back ends. Throws std::invalid_argument for an unknown name or
// a configuration the back end cannot work with (e.g. no peridyn to start).
std::unique_ptr<Executor> make_executor(const ExecutorServices& services);

// A job's folder under the store's directory: <db dir>/jobs/<id>.
std::filesystem::path job_folder(const ServerConfig& config, std::int64_t job_id);

}  // namespace peridyn::server
