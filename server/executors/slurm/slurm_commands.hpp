// The Slurm commands the slurm executor runs (sbatch, squeue, sacct, scancel),
// each a child process with a time-out, its answer read by slurm_answers.hpp.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "executors/slurm/slurm_answers.hpp"
#include "executors/slurm/slurm_config.hpp"

namespace peridyn::server {

struct CommandResult {
    bool started = false;    // the program could be executed
    bool timed_out = false;  // killed after the time-out
    int exit_code = -1;      // -1 when it did not exit normally
    std::string out, err;
};

// Runs argv (argv[0] a path) with no stdin, collecting stdout and stderr (at
// most 1 MiB each), killed after timeout_s. Never throws for the child's sake.
CommandResult run_command(const std::vector<std::string>& argv, double timeout_s);

// A Slurm command that did not run, did not answer in time, or said no.
struct SlurmCommandError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

class SlurmCommands {
public:
    // Finds the commands in config.bin_dir or on PATH; throws
    // std::invalid_argument naming the ones missing.
    explicit SlurmCommands(const SlurmConfig& config);

    // sbatch; the Slurm job id. Throws SlurmCommandError (with sbatch's own
    // message) or SlurmAnswerError.
    std::int64_t submit(const std::vector<std::string>& sbatch_arguments) const;

    // The job as squeue reports it, else as sacct does; nullopt when neither
    // knows it. Throws SlurmCommandError when squeue does not answer, and
    // SlurmAnswerError for an answer that is not the format asked for.
    std::optional<SlurmJobStatus> status(std::int64_t job_id) const;

    // scancel [--signal=NAME]; throws SlurmCommandError.
    void cancel(std::int64_t job_id, const std::string& signal = {}) const;

    const std::string& sbatch() const { return sbatch_; }

private:
    const SlurmConfig& config_;
    std::string sbatch_, squeue_, sacct_, scancel_;
};

}  // namespace peridyn::server
