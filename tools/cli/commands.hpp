// The peridyn command line: each subcommand is a function returning the exit code.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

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
    std::string solver;  // "explicit", "adr" or "implicit": that solver with its defaults; empty: the case's
};
int run_command(const RunCommandOptions& o);

struct ReproduceOptions {
    std::string out_dir;
    std::string cases_dir;
    bool quick = false;
    int threads = 0;
    double rate_scale = 0;  // > 0: override every case's rate scale
    bool auto_dt = false;   // use 0.8 x the stable step instead of the cases' dt
    std::vector<std::string> only;
    // Loading-rate study: the in-plane tearing cases again at each of these
    // rate scales (one rate for all cases), tabulated beside Table 1.
    std::vector<double> rate_study;
    // Thickness study: the through-thickness tearing cases again with a true
    // 3D lattice through the thickness.
    bool thickness_study = false;
    // Variants of every case run beside the main runs: "literal" (the study as written).
    std::vector<std::string> variants;
    std::vector<std::string> variant_only;  // non-empty: the variants run only these cases
    // Runs side by side (each on `threads` threads).
    int jobs = 1;
};
int reproduce_command(const ReproduceOptions& o);

// Exit codes: 0 success, 1 the run failed or was cancelled, 2 the case is invalid, 3 I/O error.
enum ExitCode : int { ok = 0, run_failed = 1, invalid_case = 2, io_error = 3 };

}  // namespace peridyn::cli
