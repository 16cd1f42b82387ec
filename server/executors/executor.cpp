#include "executors/executor.hpp"

#include <stdexcept>

#include "executors/process_executor.hpp"
#include "executors/slurm/slurm_executor.hpp"
#include "executors/thread_executor.hpp"

namespace peridyn::server {

std::unique_ptr<Executor> make_executor(const ExecutorServices& services) {
    const std::string& name = services.config.executor;
    if (name == "thread") {
        if (services.config.max_ranks > 1)
            throw std::invalid_argument(
                "--max-ranks " + std::to_string(services.config.max_ranks) +
                " needs --executor process or slurm: the thread executor runs one rank");
        return std::make_unique<ThreadExecutor>(services);
    }
    if (name == "process") return std::make_unique<ProcessExecutor>(services);
    if (name == "slurm") return std::make_unique<SlurmExecutor>(services);
    throw std::invalid_argument("--executor " + name + ": this peridynd knows thread, process and slurm");
}

std::filesystem::path job_folder(const ServerConfig& config, std::int64_t job_id) {
    std::filesystem::path db(config.db_path);
    std::filesystem::path dir =
        db.has_parent_path() ? db.parent_path() : std::filesystem::path(".");
    return dir / "jobs" / std::to_string(job_id);
}

}  // namespace peridyn::server
