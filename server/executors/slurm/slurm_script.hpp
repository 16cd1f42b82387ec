// One job's sbatch submission: the sbatch command line (every option there,
// so no value is ever parsed out of the script by Slurm) and the batch script.
//
// The script runs in the job folder, on the cluster's shared file system. Each
// time Slurm starts it (the first time, and again after a requeue: a failed
// node, `scontrol requeue`, preemption) it works in its own run folder
// run-<SLURM_RESTART_COUNT>/ and continues from the newest checkpoint an
// earlier run reported (the last checkpoint line of the newest earlier
// run-*/events.jsonl whose file is there), else from the server's
// resume.pdckpt, else from the start; then `srun` starts the ranks of
// `peridyn run`. The server follows each run folder's events.jsonl in turn.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "executors/slurm/slurm_config.hpp"

namespace peridyn::server {

inline constexpr const char* kSbatchScriptFile = "job.sbatch";
inline constexpr const char* kSlurmOutputFile = "slurm.out";

struct SbatchRequest {
    std::int64_t job_id = 0;         // the server's job id (in the Slurm job's name)
    std::filesystem::path folder;    // absolute; the job's working directory
    std::string peridyn;             // absolute path of the CLI on the compute nodes
    int ranks = 1;                   // srun --ntasks (the case's /parallel/ranks)
    int threads = 1;                 // --cpus-per-task and peridyn run --threads
    std::int64_t memory_mb = 512;    // --mem
    int time_limit_min = 0;          // --time, 0: none given
    std::string partition, account;  // empty: not given
    std::vector<std::string> sbatch_args, srun_args;
    double checkpoint_interval_s = 0;  // peridyn run --checkpoint-interval (0: none)
    std::int64_t max_particles = 0;    // peridyn run --max-particles
};

// sbatch's arguments after the program name, the script's path last.
std::vector<std::string> sbatch_arguments(const SbatchRequest& request,
                                          const std::filesystem::path& script);

// The batch script's text.
std::string sbatch_script(const SbatchRequest& request);

// --mem for a case whose solver footprint is estimated at estimate_bytes:
// estimate x memory_factor + memory_base_mb, at least memory_min_mb, rounded up
// to a whole MiB. Throws std::invalid_argument when it is above memory_max_mb.
std::int64_t slurm_memory_mb(std::int64_t estimate_bytes, const SlurmConfig& config);

// A word split of a --slurm-*-args flag (spaces separate; no quoting).
std::vector<std::string> split_arguments(const std::string& text);

// text as one word of a POSIX shell command ('...' with ' escaped).
std::string shell_quote(const std::string& text);

}  // namespace peridyn::server
