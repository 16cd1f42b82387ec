#include "executors/slurm/slurm_script.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace peridyn::server {

namespace fs = std::filesystem;

std::vector<std::string> split_arguments(const std::string& text) {
    std::istringstream in(text);
    std::vector<std::string> words;
    for (std::string w; in >> w;) words.push_back(w);
    return words;
}

std::string shell_quote(const std::string& text) {
    std::string out = "'";
    for (char c : text) {
        if (c == '\'')
            out += "'\\''";
        else
            out += c;
    }
    return out + "'";
}

std::int64_t slurm_memory_mb(std::int64_t estimate_bytes, const SlurmConfig& config) {
    const double mib =
        static_cast<double>(estimate_bytes < 0 ? 0 : estimate_bytes) / (1024.0 * 1024.0);
    auto mb =
        static_cast<std::int64_t>(std::ceil(mib * config.memory_factor)) + config.memory_base_mb;
    if (mb < config.memory_min_mb) mb = config.memory_min_mb;
    if (config.memory_max_mb > 0 && mb > config.memory_max_mb)
        throw std::invalid_argument(
            "the case needs " + std::to_string(mb) + " MiB on its Slurm node (estimate " +
            std::to_string(static_cast<std::int64_t>(std::ceil(mib))) + " MiB x " +
            std::to_string(config.memory_factor) + " + " + std::to_string(config.memory_base_mb) +
            " MiB), above this server's --slurm-memory-max-mb " +
            std::to_string(config.memory_max_mb));
    return mb;
}

std::vector<std::string> sbatch_arguments(const SbatchRequest& r, const fs::path& script) {
    const std::string dir = r.folder.string();
    std::vector<std::string> args = {
        "--parsable",
        "--job-name=peridyn-" + std::to_string(r.job_id),
        "--chdir=" + dir,
        "--output=" + dir + "/" + kSlurmOutputFile,
        "--error=" + dir + "/stderr.log",
        "--open-mode=append",
        // A lost node or a preemption puts the job back in Slurm's queue; the
        // script resumes from the last checkpoint.
        "--requeue",
        "--ntasks=" + std::to_string(r.ranks),
        "--cpus-per-task=" + std::to_string(r.threads),
        "--mem=" + std::to_string(r.memory_mb) + "M",
    };
    if (r.time_limit_min > 0) args.push_back("--time=" + std::to_string(r.time_limit_min));
    if (!r.partition.empty()) args.push_back("--partition=" + r.partition);
    if (!r.account.empty()) args.push_back("--account=" + r.account);
    for (const auto& a : r.sbatch_args) args.push_back(a);
    args.push_back(script.string());
    return args;
}

std::string sbatch_script(const SbatchRequest& r) {
    std::ostringstream run;
    // OpenBLAS (under CHOLMOD) otherwise starts a thread per core of the node at load.
    run << "export OPENBLAS_NUM_THREADS=\"${OPENBLAS_NUM_THREADS:-" << r.threads << "}\"\n";
    run << "exec srun --ntasks=" << r.ranks << " --cpus-per-task=" << r.threads;
    for (const auto& a : r.srun_args) run << " " << shell_quote(a);
    run << " " << shell_quote(r.peridyn) << " run \"$job_folder/case.json\" --out \"$run_folder\""
        << " --events \"$run_folder/events.jsonl\" --quiet --threads " << r.threads;
    if (r.max_particles > 0) run << " --max-particles " << r.max_particles;
    if (r.checkpoint_interval_s > 0) run << " --checkpoint-interval " << r.checkpoint_interval_s;
    run << " \"${resume[@]}\"";

    std::ostringstream s;
    s << "#!/bin/bash\n"
         "# peridyn job "
      << r.job_id
      << ", submitted by peridynd (its sbatch options are on sbatch's command line).\n"
         "# Every start by Slurm (the first, and each after a requeue) is one run folder\n"
         "# run-<SLURM_RESTART_COUNT>, continuing from the newest checkpoint an earlier run\n"
         "# reported, else from the server's resume.pdckpt, else from the start.\n"
         "set -u\n"
         "job_folder="
      << shell_quote(r.folder.string())
      << "\n"
         "cd \"$job_folder\" || { echo \"peridyn: the job folder $job_folder is not reachable on "
         "$(hostname)"
         " (it must be on a file system shared with the server)\" >&2; exit 3; }\n"
         "run=${SLURM_RESTART_COUNT:-0}\n"
         "run_folder=\"$job_folder/run-$run\"\n"
         "rm -rf \"$run_folder\" && mkdir -p \"$run_folder/snapshots\" || exit 3\n"
         "resume=()\n"
         "for ((k = run - 1; k >= 0 && ${#resume[@]} == 0; k--)); do\n"
         "  events=\"$job_folder/run-$k/events.jsonl\"\n"
         "  [[ -f \"$events\" ]] || continue\n"
         "  file=$(grep -o '\"file\":\"checkpoint_[0-9]*\\.pdckpt\"' \"$events\" | tail -n 1 | cut "
         "-d'\"' -f4)\n"
         "  if [[ -n \"$file\" && -f \"$job_folder/run-$k/$file\" ]]; then resume=(--resume "
         "\"$job_folder/run-$k/$file\"); fi\n"
         "done\n"
         "if ((${#resume[@]} == 0)) && [[ -f \"$job_folder/resume.pdckpt\" ]]; then\n"
         "  resume=(--resume \"$job_folder/resume.pdckpt\")\n"
         "fi\n"
         "echo \"peridyn: Slurm job ${SLURM_JOB_ID:-?} run $run on $(hostname)${resume[*]:+, ${resume[*]}}\" >&2\n"
      << run.str() << "\n";
    return s.str();
}

}  // namespace peridyn::server
