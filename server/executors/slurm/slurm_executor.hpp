// --executor slurm: each attempt is one Slurm batch job (slurm_script.hpp):
// `sbatch` from the job's folder, which must be on a file system the server
// and every compute node share (docs/slurm.md); `srun` starts the
// ranks of `peridyn run`. The server follows the job's state with squeue
// (sacct once squeue has forgotten it) and the run's events file in the job
// folder; cancel is `scancel` (SIGTERM to the run, which ends its events file
// with "cancelled"), server shutdown `scancel --signal=USR1` (a final
// checkpoint) then `scancel`. Slurm requeues a job whose node fails
// (`--requeue`); the script then resumes from the last checkpoint and the
// server follows the new run folder. A job Slurm ends without a result (a
// node failure it did not requeue, a preemption) goes back to the server's
// queue while attempts remain.
//
// One worker thread waits on each Slurm job, so --workers is how many jobs the
// server has in Slurm at once.
#pragma once

#include <memory>
#include <string>

#include "executors/executor.hpp"
#include "executors/slurm/slurm_commands.hpp"

namespace peridyn::server {

class SlurmExecutor final : public Executor {
public:
    // Throws std::invalid_argument when sbatch & co. or peridyn are not found
    // or a --slurm-* setting is not usable.
    explicit SlurmExecutor(const ExecutorServices& services);
    std::string name() const override { return "slurm"; }
    int max_ranks() const override { return services_.config.max_ranks; }
    JobOutcome run(const JobRecord& job, RunningJob& running, JobReporter& reporter) override;

private:
    ExecutorServices services_;
    SlurmCommands commands_;
    std::string peridyn_;
};

}  // namespace peridyn::server
