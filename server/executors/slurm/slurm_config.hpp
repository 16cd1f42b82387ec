// The slurm executor's settings (--slurm-* flags of peridynd; docs/slurm.md).
#pragma once

#include <cstdint>
#include <string>

namespace CLI {
class App;
}

namespace peridyn::server {

struct SlurmConfig {
    std::string partition;         // sbatch --partition; empty: the cluster's default
    std::string account;           // sbatch --account; empty: the submitting user's default
    int time_limit_min = 24 * 60;  // sbatch --time; 0: the partition's limit
    // sbatch --mem: the case's memory estimate times memory_factor plus
    // memory_base_mb, at least memory_min_mb; a case needing more than
    // memory_max_mb (0: no limit) fails before it is submitted.
    double memory_factor = 1.5;
    std::int64_t memory_base_mb = 256;
    std::int64_t memory_min_mb = 512;
    std::int64_t memory_max_mb = 0;
    std::string sbatch_args;  // more sbatch options, split at spaces (--qos=..., --constraint=...)
    std::string srun_args;    // more srun options (--mpi=pmix, ...)
    std::string bin_dir;      // folder of sbatch, squeue, sacct, scancel, scontrol; empty: PATH
    double poll_interval_s = 2;     // squeue/sacct at most this often per job
    double command_timeout_s = 30;  // a Slurm command that takes longer counts as not answering
    // A job Slurm no longer lists (neither squeue nor sacct) for this long is
    // finished from its events file, or failed.
    double forget_after_s = 60;
};

// Adds the --slurm-* flags to peridynd's command line.
void add_slurm_options(CLI::App& app, SlurmConfig& config);

// Throws std::invalid_argument naming the flag of a setting that cannot be
// passed to sbatch (a partition or account with characters Slurm does not
// allow in names, a negative limit).
void check_slurm_config(const SlurmConfig& config);

}  // namespace peridyn::server
