// peridynd: the peridyn lab service.
//   peridynd [--listen 127.0.0.1:8080] [--db var/peridyn.db] [--web web] [--workers N] ...
//   peridynd token add NAME [--admin] [--db PATH]   prints the new token on its last line
//   peridynd token list [--db PATH]
//   peridynd token revoke NAME [--db PATH]
#include <CLI/CLI.hpp>
#include <csignal>
#include <iostream>
#include <thread>

#include <sched.h>

#include "executors/slurm/slurm_config.hpp"
#include "http/auth.hpp"
#include "peridyn/data_paths.hpp"
#include "server.hpp"
#include "store/migrations.hpp"
#include "store/store.hpp"

using namespace peridyn::server;

namespace {

// The cores this process may run on (its affinity mask: a systemd CPUAffinity=, taskset or
// a container's cpuset), not the machine's count.
int cores_available() {
    cpu_set_t set;
    CPU_ZERO(&set);
    if (sched_getaffinity(0, sizeof set, &set) == 0 && CPU_COUNT(&set) > 0) return CPU_COUNT(&set);
    const unsigned n = std::thread::hardware_concurrency();
    return n > 0 ? static_cast<int>(n) : 1;
}

int token_add(const std::string& db, const std::string& name, bool admin) {
    Store store(db, 1);
    std::string token = generate_token();
    store.add_token(name, admin, sha256_hex(token));
    auto user = store.user_by_name(name);
    std::cout << "token for " << name << (user && user->admin ? " (admin)" : "")
              << "; it is shown only this once, keep it:\n"
              << token << std::endl;
    return 0;
}

int token_list(const std::string& db) {
    Store store(db, 1);
    for (const auto& u : store.list_users()) {
        std::cout << u.name << (u.admin ? "\tadmin" : "\tuser") << "\t" << u.active_tokens
                  << " active token(s)\tsince " << u.created_at << "\n";
    }
    return 0;
}

int token_revoke(const std::string& db, const std::string& name) {
    Store store(db, 1);
    if (!store.user_by_name(name)) {
        std::cerr << "peridynd: no user " << name << std::endl;
        return 1;
    }
    int n = store.revoke_tokens(name);
    std::cout << "revoked " << n << " token(s) of " << name << std::endl;
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    // A peer that goes away is an error on its socket, not the end of the server.
    std::signal(SIGPIPE, SIG_IGN);
    ServerConfig config;
    SlurmConfig slurm;
    CLI::App app{"peridynd: peridynamics fracture simulations as a lab service"};
    app.add_option("--listen", config.listen, "HOST:PORT to listen on (port 0: any free port)")
        ->capture_default_str();
    app.add_option("--db", config.db_path, "SQLite store, created and migrated on start")
        ->capture_default_str();
    app.add_option("--web", config.web_dir, "folder served at / (the web page)");
    app.add_option("--workers", config.workers, "jobs run at once (0: one per core it may use)")
        ->capture_default_str()
        ->check(CLI::Range(0, 256));
    app.add_option("--threads", config.threads_per_job,
                   "solver threads per job (0: the core's default)")
        ->capture_default_str()
        ->check(CLI::Range(0, 1024));
    app.add_option("--io-threads", config.io_threads, "threads serving HTTP")
        ->capture_default_str()
        ->check(CLI::Range(1, 64));
    app.add_option("--handler-threads", config.handler_threads, "threads running request handlers")
        ->capture_default_str()
        ->check(CLI::Range(1, 256));
    app.add_option("--max-header-bytes", config.max_header_bytes,
                   "request header limit (431 above)")
        ->capture_default_str();
    app.add_option("--max-body-bytes", config.max_body_bytes, "request body limit (413 above)")
        ->capture_default_str();
    app.add_option("--read-timeout", config.read_timeout_s, "seconds to receive one request")
        ->capture_default_str();
    app.add_option("--idle-timeout", config.idle_timeout_s,
                   "seconds a kept-alive connection may idle")
        ->capture_default_str();
    app.add_option("--write-timeout", config.write_timeout_s,
                   "seconds to send one response or event")
        ->capture_default_str();
    app.add_option("--max-connections", config.max_connections, "open connections before 503")
        ->capture_default_str();
    app.add_option("--heartbeat", config.heartbeat_s, "seconds between SSE heartbeats")
        ->capture_default_str();
    app.add_option("--progress-interval", config.progress_interval_s,
                   "seconds between stored progress reports")
        ->capture_default_str();
    app.add_option("--checkpoint-interval", config.checkpoint_interval_s,
                   "seconds between checkpoints of a running job, from which it resumes after a "
                   "crash (0: none)")
        ->capture_default_str()
        ->check(CLI::NonNegativeNumber);
    app.add_option("--max-queued-per-user", config.max_queued_per_user,
                   "queued jobs per user (429 above)")
        ->capture_default_str();
    app.add_option("--max-particles", config.max_particles, "particles per job (422 above)")
        ->capture_default_str();
    app.add_option("--max-attempts", config.max_attempts,
                   "server deaths a job survives before it fails")
        ->capture_default_str();
    app.add_flag("--log-requests", config.log_requests, "one stderr line per request");
    app.add_option("--study-cases", config.study_cases_dir,
                   "folder of the reproduction's case files (default: PREFIX/share/peridyn/cases "
                   "for a peridynd in PREFIX/bin, else the source tree's proto/cases; here " +
                       peridyn::default_cases_dir().string() + ")");

    app.add_option("--executor", config.executor,
                   "where jobs run: thread (inside peridynd), process (a child peridyn run each, "
                   "under mpirun "
                   "for more than one rank), slurm (an sbatch job each, docs/slurm.md)")
        ->capture_default_str()
        ->check(CLI::IsMember({"thread", "process", "slurm"}));
    app.add_option("--peridyn", config.peridyn_path,
                   "the peridyn a child runs (default: next to peridynd, then PATH)");
    app.add_option("--max-ranks", config.max_ranks,
                   "MPI ranks a job may ask for (/parallel/ranks; 422 above)")
        ->capture_default_str()
        ->check(CLI::Range(1, 4096));
    app.add_option("--mpirun", config.mpirun, "the mpirun that starts a job on more than one rank")
        ->capture_default_str();
    app.add_option(
        "--mpirun-args", config.mpirun_args,
        "extra mpirun arguments, space-separated (e.g. \"--oversubscribe --allow-run-as-root\")");
    app.add_option("--kill-grace", config.kill_grace_s,
                   "seconds a child has to stop after SIGTERM (cancel) or SIGUSR1 (shutdown) "
                   "before SIGKILL")
        ->capture_default_str()
        ->check(CLI::NonNegativeNumber);
    app.add_option("--solver-nice", config.solver_nice,
                   "how much lower the CPU priority of solver threads and children is than the "
                   "server's (0-19)")
        ->capture_default_str()
        ->check(CLI::Range(0, 19));
    app.add_flag("--solver-idle", config.solver_idle,
                 "run solver threads and children under SCHED_IDLE (Linux): they get a core only "
                 "when no other thread of the machine wants it");
    app.add_option("--child-memory-mb", config.child_memory_mb,
                   "address-space limit of each child process (each rank), MiB; 0: none")
        ->capture_default_str()
        ->check(CLI::NonNegativeNumber);

    add_slurm_options(app, slurm);

    auto* token = app.add_subcommand("token", "manage users' bearer tokens");
    token->require_subcommand(1);
    std::string name;
    bool admin = false;
    auto* add = token->add_subcommand("add", "create a user's token (and the user when new)");
    add->add_option("NAME", name, "user name")->required()->check([](const std::string& v) {
        bool ok = !v.empty() && v.size() <= 64;
        for (unsigned char c : v) ok = ok && (std::isalnum(c) || c == '_' || c == '-' || c == '.');
        return ok ? std::string() : std::string("user names are 1-64 of A-Z a-z 0-9 _ - .");
    });
    add->add_flag("--admin", admin, "the user may cancel and delete anyone's jobs");
    add->add_option("--db", config.db_path, "SQLite store")->capture_default_str();
    auto* list = token->add_subcommand("list", "list users and their active tokens");
    list->add_option("--db", config.db_path, "SQLite store")->capture_default_str();
    auto* revoke = token->add_subcommand("revoke", "revoke every token of a user");
    revoke->add_option("NAME", name, "user name")->required();
    revoke->add_option("--db", config.db_path, "SQLite store")->capture_default_str();

    CLI11_PARSE(app, argc, argv);

    try {
        if (add->parsed()) return token_add(config.db_path, name, admin);
        if (list->parsed()) return token_list(config.db_path);
        if (revoke->parsed()) return token_revoke(config.db_path, name);
        if (config.workers == 0) config.workers = cores_available();
        Server server(config, slurm);
        return server.run();
    } catch (const ForeignDatabase& e) {
        std::cerr << "peridynd: " << e.what() << std::endl;
        return 2;
    } catch (const std::exception& e) {
        std::cerr << "peridynd: " << e.what() << std::endl;
        return 1;
    }
}
