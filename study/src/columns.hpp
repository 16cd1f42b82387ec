// The study's tables as data: the row each table is made of, and its columns
// (columns.cpp). tables.cpp gathers the rows from the members' results.
#pragma once

#include <optional>
#include <string>

#include "analysis.hpp"
#include "table_spec.hpp"

namespace peridyn::study::detail {

// A bending run (scb-mode1, scb-mixed) and its quasi-static reference.
struct BendingRun {
    std::string name;
    Peak peak;  // of the apex force
    CrackPath crack;
    double crack_length_m = 0, crack_fit_length_m = 0;
    bool quasi_static_planned = false;
    std::optional<Peak> quasi_static;
    double quasi_static_wall_s = 0;
};

// The notch-tip mixity of a bending run.
struct MixityRun {
    std::string name;
    Mixity mixity;
    double crack_angle_deg = 0;  // of the bending run itself
};

// An in-plane tearing run beside the study's Table 1 row of its Delta_y.
struct TearXRun {
    StudyRow study;
    TearXRow x;
    bool quasi_static_planned = false;
    std::optional<TearXRow> quasi_static;
    double rate_scale = 0;
    bool main_runs = true;  // at the main runs' rate scale
    std::int64_t steps = 0;
    double wall_s = 0;
};

// A through-thickness tearing run.
struct TearZRun {
    std::string case_name;
    std::string thickness = "layers";  // or "lattice" (the thickness study)
    TearZRow z;
    std::int64_t particles = 0, bonds = 0, steps = 0;
    double wall_s = 0;
    bool confined() const { return case_name == "tear-z-confined"; }
};

// One left-support position of the mixed-mode sweep.
struct SweepRun {
    std::string variant;
    double left_support_x_mm = 0;
    double peak_N = 0, sliding_over_opening = 0, mts_kink_angle_deg = 0;
    CrackPath crack;
    double crack_length_m = 0, crack_fit_length_m = 0;
    // Only a crack that runs the length its angle is fitted over has a direction.
    bool runs() const { return crack_length_m >= crack_fit_length_m; }
};

const TableSpec<BendingRun>& bending_table();
const TableSpec<MixityRun>& mixity_table();
const TableSpec<TearXRun>& table1();
const TableSpec<TearXRun>& rate_study_table();
const TableSpec<TearZRun>& tear_z_table();
const TableSpec<TearZRun>& thickness_study_table();
const TableSpec<SweepRun>& mixed_sweep_table();

}  // namespace peridyn::study::detail
