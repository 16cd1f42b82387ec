// The bond kernel alone, both implementations in the same run: the scalar
// reference and the vector one (AVX-512 or AVX2 + FMA, as built). Builds the
// kernel tests' simple-cubic block
// (tests/core/box_case.hpp: the study's material, delta = 3 h, partial
// volumes), displaces it by a smooth field so every bond carries force, and
// times PmbForce::compute on 1 and 2 threads.
// Prints bond evaluations per second, the simd/scalar ratio, and the largest
// difference between the two kernels' force densities.
//
//   kernel_bench [edge=60] [seconds=2]
//   kernel_bench CASE.json [seconds=2]   the case's body and bonds, with its surface
//                                         correction (the kernel's corrected variant) if set
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <vector>

#include "bond_family.hpp"
#include "box_case.hpp"
#include "peridyn/case.hpp"
#include "force/pmb_force.hpp"
#include "simulation_impl.hpp"

using namespace peridyn;
using detail::PmbForce;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

struct Timing {
    double bond_evals_per_s = 0;
    std::vector<double> force;
};

Timing time_kernel(detail::BondFamily& bonds, const std::vector<double>& pos,
                   const std::vector<double>& vol, double c, int threads, PmbForce::Kernel kernel,
                   double budget_s) {
    PmbForce force(c, 1.0, threads, kernel);
    force.partition(bonds);
    Timing t;
    t.force.assign(pos.size(), 0.0);
    force.compute(bonds, pos, vol, t.force, false);  // warm-up, first touch
    double best = 1e300;
    const auto t_all = std::chrono::steady_clock::now();
    do {
        const auto t0 = std::chrono::steady_clock::now();
        for (int r = 0; r < 5; ++r) force.compute(bonds, pos, vol, t.force, true);
        best = std::min(best, seconds_since(t0) / 5);
    } while (seconds_since(t_all) < budget_s);
    t.bond_evals_per_s = double(bonds.bond_count()) / best;
    return t;
}

void print_family(const char* what, const detail::Body& body, const detail::BondFamily& bonds) {
    std::printf(
        "%s: %lld particles, %lld bonds (each once), %.2f B/bond, %lld slots (%.1f %% of lanes "
        "filled; %lld "
        "split off by bond class), %zu classes, surface correction %s, vector kernel %s\n",
        what, (long long)body.size(), (long long)bonds.bond_count(), bonds.bytes_per_bond(),
        (long long)bonds.slot_count(),
        100.0 * double(bonds.bond_count()) / (8.0 * double(bonds.slot_count())),
        (long long)bonds.split_slots, bonds.classes.size(),
        bonds.surface_factor.empty() ? "off" : "on",
        PmbForce::simd_available() ? PmbForce::simd_name() : "not built (scalar only)");
}

void compare_kernels(detail::BondFamily& bonds, const std::vector<double>& pos,
                     const std::vector<double>& vol, double micromodulus, double budget) {
    std::printf("threads  scalar bond-evals/s  simd bond-evals/s  simd/scalar  max |dF|/max |F|\n");
    for (int threads : {1, 2}) {
        const Timing s =
            time_kernel(bonds, pos, vol, micromodulus, threads, PmbForce::Kernel::scalar, budget);
        const Timing v =
            time_kernel(bonds, pos, vol, micromodulus, threads, PmbForce::Kernel::simd, budget);
        double diff = 0, scale = 0;
        for (std::size_t k = 0; k < s.force.size(); ++k) {
            diff = std::max(diff, std::abs(s.force[k] - v.force[k]));
            scale = std::max(scale, std::abs(s.force[k]));
        }
        std::printf("%7d  %19.3e  %17.3e  %11.2f  %.2e\n", threads, s.bond_evals_per_s,
                    v.bond_evals_per_s, v.bond_evals_per_s / s.bond_evals_per_s, diff / scale);
    }
}

// A smooth displacement of 1e-3 strain amplitude over `extent`: below s0, so no bond breaks.
std::vector<double> displaced(const std::vector<double>& reference, double h, double extent) {
    std::vector<double> pos = reference;
    for (std::size_t k = 0; k < pos.size(); ++k)
        pos[k] += 1e-3 * extent * std::sin(pos[k] / (7 * h) + double(k % 3));
    return pos;
}

}  // namespace

int main(int argc, char** argv) {
    const std::string first = argc > 1 ? argv[1] : "60";
    const double budget = argc > 2 ? std::atof(argv[2]) : 2.0;
    if (first.size() > 5 && first.substr(first.size() - 5) == ".json") {
        const auto loaded = load_case_file(first);
        if (!loaded.ok()) {
            for (const auto& e : loaded.errors) std::fprintf(stderr, "%s\n", e.to_string().c_str());
            return 2;
        }
        detail::SimulationState st(*loaded.value, RunOptions{2});
        print_family(first.c_str(), st.body, st.bonds);
        const double h = loaded.value->discretization.spacing;
        const auto pos = displaced(st.body.reference, h, 10 * h);
        compare_kernels(st.bonds, pos, st.body.volume, micromodulus(st.cs), budget);
        if (!st.bonds.surface_factor.empty()) {
            // The cost of the correction: the same family without it, in the same run.
            std::vector<double> factors;
            factors.swap(st.bonds.surface_factor);
            std::printf("threads  simd bond-evals/s without the surface correction\n");
            for (int threads : {1, 2})
                std::printf("%7d  %17.3e\n", threads,
                            time_kernel(st.bonds, pos, st.body.volume, micromodulus(st.cs),
                                        threads, PmbForce::Kernel::simd, budget)
                                .bond_evals_per_s);
        }
        return 0;
    }
    const int edge = std::atoi(first.c_str());
    const double h = 1.25e-3;
    // The kernel tests' block (bonds that cannot break: s0 = 1 here as in PmbForce below).
    const nlohmann::json doc = test::box_case(edge, edge, edge, h);
    const auto loaded = load_case(doc);
    if (!loaded.ok()) {
        for (const auto& e : loaded.errors) std::fprintf(stderr, "%s\n", e.to_string().c_str());
        return 2;
    }
    const Case& c = *loaded.value;
    const detail::Body body = detail::build_body(c);
    detail::BondFamily bonds = detail::build_bond_family(body, c);
    const double delta = c.discretization.horizon;
    const double micromodulus = 12 * c.material.E / (M_PI * std::pow(delta, 4));
    print_family(("block " + std::to_string(edge) + "^3").c_str(), body, bonds);
    compare_kernels(bonds, displaced(body.reference, h, edge * h), body.volume, micromodulus,
                    budget);
    return 0;
}
