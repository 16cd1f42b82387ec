#include "executors/slurm/slurm_config.hpp"

#include <CLI/CLI.hpp>
#include <cctype>
#include <stdexcept>

namespace peridyn::server {

void add_slurm_options(CLI::App& app, SlurmConfig& c) {
    const char* group = "Slurm executor (--executor slurm)";
    app.add_option("--slurm-partition", c.partition, "sbatch --partition (default: the cluster's)")
        ->group(group);
    app.add_option("--slurm-account", c.account,
                   "sbatch --account (default: the submitting user's)")
        ->group(group);
    app.add_option("--slurm-time-limit", c.time_limit_min,
                   "sbatch --time in minutes (0: the partition's limit)")
        ->capture_default_str()
        ->check(CLI::NonNegativeNumber)
        ->group(group);
    app.add_option(
           "--slurm-memory-factor", c.memory_factor,
           "sbatch --mem: the case's memory estimate times this, plus --slurm-memory-base-mb")
        ->capture_default_str()
        ->check(CLI::Range(1.0, 100.0))
        ->group(group);
    app.add_option("--slurm-memory-base-mb", c.memory_base_mb, "MiB added to every job's --mem")
        ->capture_default_str()
        ->check(CLI::NonNegativeNumber)
        ->group(group);
    app.add_option("--slurm-memory-min-mb", c.memory_min_mb,
                   "the smallest --mem a job asks for, MiB")
        ->capture_default_str()
        ->check(CLI::PositiveNumber)
        ->group(group);
    app.add_option("--slurm-memory-max-mb", c.memory_max_mb,
                   "a job needing more MiB fails before it is submitted (0: no limit)")
        ->capture_default_str()
        ->check(CLI::NonNegativeNumber)
        ->group(group);
    app.add_option("--slurm-sbatch-args", c.sbatch_args, "more sbatch options, separated by spaces")
        ->group(group);
    app.add_option("--slurm-srun-args", c.srun_args,
                   "more srun options, separated by spaces (e.g. --mpi=pmix)")
        ->group(group);
    app.add_option("--slurm-bin", c.bin_dir,
                   "folder of sbatch, squeue, sacct, scancel (default: PATH)")
        ->group(group);
    app.add_option("--slurm-poll", c.poll_interval_s,
                   "seconds between squeue/sacct queries of a job")
        ->capture_default_str()
        ->check(CLI::Range(0.1, 3600.0))
        ->group(group);
    app.add_option("--slurm-command-timeout", c.command_timeout_s,
                   "seconds a Slurm command may take")
        ->capture_default_str()
        ->check(CLI::Range(1.0, 3600.0))
        ->group(group);
    app.add_option(
           "--slurm-forget-after", c.forget_after_s,
           "seconds a job may be unknown to squeue and sacct before its events file decides")
        ->capture_default_str()
        ->check(CLI::Range(1.0, 86400.0))
        ->group(group);
}

namespace {

// Slurm's partition and account names: letters, digits, '_', '-', '.'.
void check_name(const std::string& flag, const std::string& value) {
    for (unsigned char ch : value)
        if (!std::isalnum(ch) && ch != '_' && ch != '-' && ch != '.')
            throw std::invalid_argument(flag + " '" + value +
                                        "': a Slurm name is letters, digits, '_', '-' and '.'");
}

}  // namespace

void check_slurm_config(const SlurmConfig& c) {
    check_name("--slurm-partition", c.partition);
    check_name("--slurm-account", c.account);
    if (c.time_limit_min < 0)
        throw std::invalid_argument("--slurm-time-limit must be 0 or more minutes");
    if (!(c.memory_factor >= 1))
        throw std::invalid_argument("--slurm-memory-factor must be 1 or more");
    if (c.memory_base_mb < 0 || c.memory_min_mb <= 0 || c.memory_max_mb < 0)
        throw std::invalid_argument(
            "--slurm-memory-base-mb, --slurm-memory-min-mb, --slurm-memory-max-mb: MiB >= 0");
    if (c.memory_max_mb > 0 && c.memory_max_mb < c.memory_min_mb)
        throw std::invalid_argument("--slurm-memory-max-mb " + std::to_string(c.memory_max_mb) +
                                    " is below --slurm-memory-min-mb " +
                                    std::to_string(c.memory_min_mb));
    if (!(c.poll_interval_s > 0) || !(c.command_timeout_s > 0) || !(c.forget_after_s > 0))
        throw std::invalid_argument(
            "--slurm-poll, --slurm-command-timeout, --slurm-forget-after must be > 0 s");
}

}  // namespace peridyn::server
