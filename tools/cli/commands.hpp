// The peridyn command line: each subcommand is a function returning the exit code.
#pragma once

#include <cstdint>
#include <string>

namespace peridyn::cli {

struct ValidateOptions {
    std::string case_path;
    bool json = false;
    std::int64_t max_particles = 5'000'000;
};
int validate_command(const ValidateOptions& o);

struct RunCommandOptions {
    std::string case_path;
    std::string out_dir;
    int threads = 0;
    bool quiet = false;
    std::int64_t max_particles = 5'000'000;
};
int run_command(const RunCommandOptions& o);

// Exit codes: 0 success, 1 the run failed or was cancelled, 2 the case is invalid, 3 I/O error.
enum ExitCode : int { ok = 0, run_failed = 1, invalid_case = 2, io_error = 3 };

}  // namespace peridyn::cli
