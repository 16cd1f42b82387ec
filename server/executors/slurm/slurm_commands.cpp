#include "executors/slurm/slurm_commands.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <sstream>

namespace peridyn::server {

namespace fs = std::filesystem;

namespace {

constexpr std::size_t kMaxAnswerBytes = 1 << 20;

bool executable(const fs::path& p) {
    std::error_code ec;
    return fs::is_regular_file(p, ec) && access(p.c_str(), X_OK) == 0;
}

std::string find_command(const std::string& bin_dir, const std::string& name) {
    if (!bin_dir.empty()) {
        fs::path p = fs::path(bin_dir) / name;
        return executable(p) ? fs::absolute(p).string() : std::string();
    }
    const char* path = std::getenv("PATH");
    std::istringstream dirs(path ? path : "/usr/local/bin:/usr/bin:/bin");
    for (std::string dir; std::getline(dirs, dir, ':');)
        if (!dir.empty() && executable(fs::path(dir) / name))
            return (fs::path(dir) / name).string();
    return {};
}

bool r_ok(const CommandResult& r) { return r.started && !r.timed_out && r.exit_code == 0; }

// One line for an error message: the command's stderr, else its stdout.
std::string said(const CommandResult& r) {
    std::string text = r.err.empty() ? r.out : r.err;
    while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
    for (auto& c : text)
        if (c == '\n') c = ' ';
    if (text.size() > 400) text = text.substr(0, 400) + "...";
    return text.empty() ? "no message" : text;
}

std::string failure(const std::string& what, const CommandResult& r, double timeout_s) {
    if (!r.started) return what + " could not be started";
    if (r.timed_out)
        return what + " did not answer within " + std::to_string(static_cast<int>(timeout_s)) +
               " s";
    return what + " exited with code " + std::to_string(r.exit_code) + ": " + said(r);
}

}  // namespace

CommandResult run_command(const std::vector<std::string>& argv, double timeout_s) {
    CommandResult result;
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    int out[2], err[2];
    if (pipe2(out, O_CLOEXEC) != 0) return result;
    if (pipe2(err, O_CLOEXEC) != 0) {
        close(out[0]);
        close(out[1]);
        return result;
    }
    pid_t pid = fork();
    if (pid < 0) {
        for (int fd : {out[0], out[1], err[0], err[1]}) close(fd);
        return result;
    }
    if (pid == 0) {
        // Only async-signal-safe calls between fork and exec.
        sigset_t none;
        sigemptyset(&none);
        sigprocmask(SIG_SETMASK, &none, nullptr);
        signal(SIGPIPE, SIG_DFL);
        int in = open("/dev/null", O_RDONLY);
        if (in < 0) _exit(127);
        dup2(in, 0);
        dup2(out[1], 1);
        dup2(err[1], 2);
#ifdef SYS_close_range
        if (syscall(SYS_close_range, 3u, ~0u, 0u) != 0)
#endif
            for (int fd = 3; fd < 65536; ++fd) close(fd);
        execv(args[0], args.data());
        _exit(127);
    }
    close(out[1]);
    close(err[1]);
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    pollfd fds[2] = {{out[0], POLLIN, 0}, {err[0], POLLIN, 0}};
    std::string* sinks[2] = {&result.out, &result.err};
    int open_fds = 2;
    char buffer[4096];
    while (open_fds > 0) {
        auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
            deadline - std::chrono::steady_clock::now());
        if (left.count() <= 0) {
            result.timed_out = true;
            kill(pid, SIGKILL);
            break;
        }
        int n = poll(fds, 2, static_cast<int>(left.count()));
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) break;
        for (int i = 0; i < 2; ++i) {
            if (fds[i].fd < 0 || !(fds[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
            ssize_t got = read(fds[i].fd, buffer, sizeof buffer);
            if (got > 0) {
                if (sinks[i]->size() < kMaxAnswerBytes)
                    sinks[i]->append(buffer, static_cast<std::size_t>(got));
            } else if (got == 0 || errno != EINTR) {
                close(fds[i].fd);
                fds[i].fd = -1;
                --open_fds;
            }
        }
    }
    for (auto& f : fds)
        if (f.fd >= 0) close(f.fd);
    int status = 0;
    while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    result.started = !(WIFEXITED(status) && WEXITSTATUS(status) == 127 && result.err.empty());
    if (WIFEXITED(status)) result.exit_code = WEXITSTATUS(status);
    return result;
}

SlurmCommands::SlurmCommands(const SlurmConfig& config) : config_(config) {
    std::string missing;
    for (auto [name, where] : {std::pair{"sbatch", &sbatch_}, std::pair{"squeue", &squeue_},
                               std::pair{"sacct", &sacct_}, std::pair{"scancel", &scancel_}}) {
        *where = find_command(config.bin_dir, name);
        if (where->empty()) missing += std::string(missing.empty() ? "" : ", ") + name;
    }
    if (!missing.empty())
        throw std::invalid_argument("--executor slurm: " + missing + " not found " +
                                    (config.bin_dir.empty()
                                         ? std::string("on PATH (Debian package slurm-client)")
                                         : "in --slurm-bin " + config.bin_dir));
}

std::int64_t SlurmCommands::submit(const std::vector<std::string>& sbatch_arguments) const {
    std::vector<std::string> argv{sbatch_};
    argv.insert(argv.end(), sbatch_arguments.begin(), sbatch_arguments.end());
    auto r = run_command(argv, config_.command_timeout_s);
    if (!r.started || r.timed_out || r.exit_code != 0)
        throw SlurmCommandError(failure("sbatch", r, config_.command_timeout_s));
    return parse_sbatch_job_id(r.out);
}

std::optional<SlurmJobStatus> SlurmCommands::status(std::int64_t job_id) const {
    const std::string id = std::to_string(job_id);
    auto q = run_command({squeue_, "--noheader", "--states=all", "--jobs=" + id,
                          std::string("--format=") + kSqueueFormat},
                         config_.command_timeout_s);
    // squeue answers an id it has forgotten with "Invalid job id specified" and code 1.
    const bool forgotten = !r_ok(q) && q.err.find("Invalid job id specified") != std::string::npos;
    if (!forgotten && !r_ok(q))
        throw SlurmCommandError(failure("squeue", q, config_.command_timeout_s));
    if (!forgotten) {
        if (auto s = parse_squeue(q.out, job_id)) return s;
    }
    auto a = run_command({sacct_, "--noheader", "--parsable2", "--jobs=" + id,
                          std::string("--format=") + kSacctFormat},
                         config_.command_timeout_s);
    // Without accounting (no slurmdbd) sacct has nothing to say: not an error.
    if (!r_ok(a)) return std::nullopt;
    return parse_sacct(a.out, job_id);
}

void SlurmCommands::cancel(std::int64_t job_id, const std::string& signal) const {
    std::vector<std::string> argv{scancel_};
    if (!signal.empty()) argv.push_back("--signal=" + signal);
    argv.push_back(std::to_string(job_id));
    auto r = run_command(argv, config_.command_timeout_s);
    if (!r_ok(r)) throw SlurmCommandError(failure("scancel", r, config_.command_timeout_s));
}

}  // namespace peridyn::server
