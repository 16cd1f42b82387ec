// STREAM-style memory bandwidth probe: the machine's limit for a kernel that
// streams its bond arrays from memory. Two loops over arrays far larger than
// the last-level cache, best of several repeats, at each requested thread count:
//   triad: a[i] = b[i] + s * c[i]   counted as 24 B per element (STREAM's rule:
//          the write-allocate read of a[] is not counted)
//   read:  sum += a[i]              8 B per element, read only
// Prints one JSON object per thread count on stdout, e.g.
//   {"threads":1,"array_mib":256,"triad_GB_per_s":..,"read_GB_per_s":..}
// Usage: stream_bandwidth [--mib N] [--repeats R] [--threads 1,2]
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

namespace {

struct Options {
    std::size_t array_mib = 256;  // per array; three arrays are allocated
    int repeats = 10;
    std::vector<int> threads{1, 2};
};

Options parse_options(int argc, char** argv) {
    Options o;
    for (int i = 1; i < argc; ++i) {
        const std::string arg = argv[i];
        auto value = [&]() -> std::string {
            if (i + 1 >= argc) {
                std::fprintf(stderr, "stream_bandwidth: %s needs a value\n", arg.c_str());
                std::exit(64);
            }
            return argv[++i];
        };
        if (arg == "--mib") {
            o.array_mib = std::stoul(value());
        } else if (arg == "--repeats") {
            o.repeats = std::stoi(value());
        } else if (arg == "--threads") {
            o.threads.clear();
            std::stringstream list(value());
            for (std::string t; std::getline(list, t, ',');) o.threads.push_back(std::stoi(t));
        } else {
            std::fprintf(stderr, "usage: stream_bandwidth [--mib N] [--repeats R] [--threads 1,2]\n");
            std::exit(64);
        }
    }
    if (o.array_mib < 1 || o.repeats < 1 || o.threads.empty()) {
        std::fprintf(stderr, "stream_bandwidth: --mib and --repeats must be >= 1, --threads non-empty\n");
        std::exit(64);
    }
    return o;
}

double seconds_since(std::chrono::steady_clock::time_point start) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

int main(int argc, char** argv) {
    const Options opt = parse_options(argc, argv);
    const std::size_t n = opt.array_mib * 1024 * 1024 / sizeof(double);

    // Raw arrays, first touched by the threads that later stream them.
    std::unique_ptr<double[]> a_store(new double[n]), b_store(new double[n]), c_store(new double[n]);
    // Plain pointers: through a shared unique_ptr the loops would reload it
    // every iteration and lose vectorisation.
    double* const a = a_store.get();
    double* const b = b_store.get();
    double* const c = c_store.get();
    const int max_threads = *std::max_element(opt.threads.begin(), opt.threads.end());
    omp_set_num_threads(max_threads);
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
        a[i] = 0.0;
        b[i] = 1.0;
        c[i] = 2.0;
    }

    double checksum = 0;
    for (int threads : opt.threads) {
        omp_set_num_threads(threads);
        const double scalar = 0.5;
        double best_triad_s = std::numeric_limits<double>::max();
        double best_read_s = std::numeric_limits<double>::max();
        for (int r = 0; r < opt.repeats; ++r) {
            auto t0 = std::chrono::steady_clock::now();
#pragma omp parallel for schedule(static)
            for (std::size_t i = 0; i < n; ++i) a[i] = b[i] + scalar * c[i];
            best_triad_s = std::min(best_triad_s, seconds_since(t0));

            double sum = 0;
            t0 = std::chrono::steady_clock::now();
            // simd lets the reduction use several accumulators, so the loop is
            // bound by memory, not by the latency of one floating-point add chain.
#pragma omp parallel for simd schedule(static) reduction(+ : sum)
            for (std::size_t i = 0; i < n; ++i) sum += a[i];
            best_read_s = std::min(best_read_s, seconds_since(t0));
            checksum += sum;
        }
        const double triad_GB_per_s = 24.0 * static_cast<double>(n) / best_triad_s / 1e9;
        const double read_GB_per_s = 8.0 * static_cast<double>(n) / best_read_s / 1e9;
        std::printf(
            "{\"threads\":%d,\"array_mib\":%zu,\"repeats\":%d,\"triad_GB_per_s\":%.3f,"
            "\"read_GB_per_s\":%.3f}\n",
            threads, opt.array_mib, opt.repeats, triad_GB_per_s, read_GB_per_s);
        std::fflush(stdout);
    }
    // Keeps the read loop observable to the optimiser; expected 2.0 * n * repeats * counts.
    std::fprintf(stderr, "stream_bandwidth: checksum %.6e\n", checksum);
    return 0;
}
