// A real peridynd started for a test: its own temporary folder and store, a
// free loopback port (it binds port 0 and prints the one it got), and
// SIGTERM / kill -9 on demand.
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <string>
#include <vector>

namespace peridyn::test {

std::filesystem::path make_temp_dir(const std::string& prefix);

// Runs `peridynd token add NAME [--admin] --db DB`; returns its last output line.
std::string add_token(const std::filesystem::path& db, const std::string& name, bool admin = false);

// A temporary folder holding a store with user alice's token; removed, with
// everything in it, when the test ends (also when an assertion ends it early).
// Declare it before the servers that use it, so that they stop first.
struct ScratchStore {
    explicit ScratchStore(const std::string& prefix);
    ~ScratchStore();
    ScratchStore(const ScratchStore&) = delete;
    ScratchStore& operator=(const ScratchStore&) = delete;
    std::filesystem::path dir, db;
    std::string alice_token;
};

// Runs peridynd with args, returning its exit status and what it printed.
int run_peridynd(const std::vector<std::string>& args, std::string* output = nullptr);

class ServerProcess {
public:
    ServerProcess(std::filesystem::path db, std::vector<std::string> extra_args = {});
    ~ServerProcess();
    ServerProcess(const ServerProcess&) = delete;
    ServerProcess& operator=(const ServerProcess&) = delete;

    void start();
    // SIGTERM, then the exit status (or -1 if it had to be killed after timeout_s).
    int terminate(double timeout_s = 20);
    void kill9();
    bool running() const { return pid_ > 0; }
    unsigned short port() const { return port_; }
    pid_t pid() const { return pid_; }
    std::string log() const;  // its stderr so far

private:
    std::filesystem::path db_;
    std::vector<std::string> args_;
    std::filesystem::path log_path_;
    pid_t pid_ = -1;
    unsigned short port_ = 0;
};

}  // namespace peridyn::test
