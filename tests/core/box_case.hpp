// The block case every kernel test and the kernel benchmark start from, as a
// JSON document for peridyn::load_case. No test framework here, so that
// bench/kernel_bench can build the same block.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>

namespace peridyn::test {

using nlohmann::json;

// PVC foam of the study (model.md): E = 227 MPa, rho = 200 kg/m^3.
inline constexpr double kFoamE = 227e6;
inline constexpr double kFoamDensity = 200;

// A box of nx x ny x nz lattice cells of spacing h, lower corner at the origin,
// horizon 3h, partial volumes, no surface correction, bonds that cannot break
// (s0 = 1), one explicit stage of `steps` steps. Tests edit what they need.
inline json box_case(int nx, int ny, int nz, double h, std::int64_t steps = 1) {
    return {
        {"schema_version", 1},
        {"name", "test-box"},
        {"material",
         {{"E", kFoamE},
          {"density", kFoamDensity},
          {"critical_stretch", {{"rule", "direct"}, {"s0", 1.0}}}}},
        {"geometry",
         {{"shape", "box"}, {"min", {0.0, 0.0, 0.0}}, {"max", {nx * h, ny * h, nz * h}}}},
        {"discretization",
         {{"spacing", h},
          {"horizon_factor", 3},
          {"thickness", {{"mode", "lattice"}}},
          {"volume_correction", "partial"}}},
        {"stages",
         json::array({{{"name", "run"}, {"end", {{"type", "steps"}, {"steps", steps}}}}})},
        {"solver", {{"type", "explicit"}, {"safety_factor", 0.5}}},
        {"outputs",
         {{"observables",
           json::array({{{"name", "all_x"},
                         {"force", {{"region", "all"}, {"component", "x"}}},
                         {"displacement", {{"region", "all"}, {"component", "x"}}}}})},
          {"curve_every", 1000000}}},
    };
}

}  // namespace peridyn::test
