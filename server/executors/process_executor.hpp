// --executor process: each attempt is a child `peridyn run` (under
// `mpirun -np N` for a case asking N > 1 ranks, up to --max-ranks) in the
// job's folder, niced, in its own process group, followed through its events
// file. Cancel is SIGTERM, shutdown SIGUSR1 (a final checkpoint), each
// followed by SIGKILL after --kill-grace. A child that crashes fails its job
// (a fault of its own: SIGSEGV, SIGABRT, ...) or re-queues it (killed from
// outside: SIGKILL, as the out-of-memory killer does, while attempts remain);
// the server and the other jobs carry on.
#pragma once

#include <string>
#include <vector>

#include "executors/executor.hpp"

namespace peridyn::server {

// The peridyn CLI a child runs: --peridyn, else next to peridynd (or the build
// tree's tools/cli), else PATH. Empty when none is found.
std::string find_peridyn(const ServerConfig& config);
// An executable on PATH (or the path itself when it has a '/'); empty when none.
std::string find_program(const std::string& name);

// The command line of one attempt (argv[0] an absolute path).
std::vector<std::string> child_command(const ServerConfig& config, const std::string& peridyn,
                                       const std::string& mpirun, const JobRecord& job,
                                       const std::filesystem::path& folder, bool resume);

class ProcessExecutor final : public Executor {
public:
    explicit ProcessExecutor(const ExecutorServices& services);
    std::string name() const override { return "process"; }
    int max_ranks() const override { return services_.config.max_ranks; }
    JobOutcome run(const JobRecord& job, RunningJob& running, JobReporter& reporter) override;

private:
    JobOutcome attempt(const JobRecord& job, RunningJob& running, JobReporter& reporter,
                       bool resume, bool& resume_refused);

    ExecutorServices services_;
    std::string peridyn_;
    std::string mpirun_;  // empty when --max-ranks is 1
};

}  // namespace peridyn::server
