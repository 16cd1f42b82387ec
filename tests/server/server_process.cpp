#include "server_process.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace peridyn::test {

namespace fs = std::filesystem;

fs::path make_temp_dir(const std::string& prefix) {
    std::string pattern = (fs::temp_directory_path() / (prefix + "-XXXXXX")).string();
    if (!mkdtemp(pattern.data())) throw std::runtime_error("mkdtemp failed");
    return pattern;
}

ScratchStore::ScratchStore(const std::string& prefix)
    : dir(make_temp_dir(prefix)), db(dir / "store.db"), alice_token(add_token(db, "alice")) {}

ScratchStore::~ScratchStore() {
    std::error_code ignored;
    fs::remove_all(dir, ignored);
}

int run_peridynd(const std::vector<std::string>& args, std::string* output) {
    std::string command = PERIDYND;
    for (const auto& a : args) command += " '" + a + "'";
    command += " 2>&1";
    FILE* pipe = popen(command.c_str(), "r");
    if (!pipe) throw std::runtime_error("popen failed");
    std::string text;
    char buf[4096];
    std::size_t n;
    while ((n = fread(buf, 1, sizeof buf, pipe)) > 0) text.append(buf, n);
    int status = pclose(pipe);
    if (output) *output = text;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string add_token(const fs::path& db, const std::string& name, bool admin) {
    std::vector<std::string> args = {"token", "add", name, "--db", db.string()};
    if (admin) args.push_back("--admin");
    std::string output;
    if (run_peridynd(args, &output) != 0) throw std::runtime_error("token add failed: " + output);
    while (!output.empty() && output.back() == '\n') output.pop_back();
    return output.substr(output.rfind('\n') + 1);
}

ServerProcess::ServerProcess(fs::path db, std::vector<std::string> extra_args)
    : db_(std::move(db)), args_(std::move(extra_args)) {
    log_path_ = db_.parent_path() / ("peridynd-" + db_.stem().string() + ".log");
}

ServerProcess::~ServerProcess() {
    if (pid_ > 0) terminate(10);
}

void ServerProcess::start() {
    int out[2];
    if (pipe(out) != 0) throw std::runtime_error("pipe failed");
    std::vector<std::string> argv_text = {PERIDYND, "--listen", "127.0.0.1:0", "--db", db_.string()};
    argv_text.insert(argv_text.end(), args_.begin(), args_.end());
    // Solvers at the server's own priority unless a test asks (test_solver_priority does):
    // ctest runs other tests beside this one at nice 0, and a niced solver would wait on
    // them instead of on this server's request threads, which is what the nice is for.
    if (std::find(args_.begin(), args_.end(), "--solver-nice") == args_.end())
        argv_text.insert(argv_text.end(), {"--solver-nice", "0"});
    pid_ = fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ == 0) {
        int log = open(log_path_.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
        dup2(out[1], 1);
        dup2(log, 2);
        close(out[0]);
        std::vector<char*> argv;
        for (auto& a : argv_text) argv.push_back(a.data());
        argv.push_back(nullptr);
        execv(argv[0], argv.data());
        _exit(127);
    }
    close(out[1]);
    // The first line on stdout: "peridynd listening on http://127.0.0.1:PORT".
    std::string line;
    auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (line.find('\n') == std::string::npos) {
        pollfd p{out[0], POLLIN, 0};
        auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
        if (left.count() <= 0 || poll(&p, 1, static_cast<int>(left.count())) <= 0) break;
        char c[256];
        auto n = read(out[0], c, sizeof c);
        if (n <= 0) break;
        line.append(c, static_cast<std::size_t>(n));
    }
    close(out[0]);
    auto colon = line.rfind(':');
    if (line.find("listening on") == std::string::npos || colon == std::string::npos) {
        kill9();
        throw std::runtime_error("peridynd did not start: `" + line + "`\n" + log());
    }
    port_ = static_cast<unsigned short>(std::stoi(line.substr(colon + 1)));
}

int ServerProcess::terminate(double timeout_s) {
    if (pid_ <= 0) return -1;
    ::kill(pid_, SIGTERM);
    auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    int status = 0;
    while (std::chrono::steady_clock::now() < deadline) {
        if (waitpid(pid_, &status, WNOHANG) == pid_) {
            pid_ = -1;
            return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    kill9();
    return -1;
}

void ServerProcess::kill9() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
    pid_ = -1;
}

std::string ServerProcess::log() const {
    std::ifstream in(log_path_);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

}  // namespace peridyn::test
