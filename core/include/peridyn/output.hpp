// Writers for results: ParaView-readable VTU, CSV curves and particle tables.
#pragma once

#include <ostream>
#include <string>
#include <vector>

#include "peridyn/case.hpp"
#include "peridyn/run_observer.hpp"
#include "peridyn/simulation.hpp"

namespace peridyn {

// VTK XML UnstructuredGrid, one VTK_VERTEX cell per particle, point data
// "damage" and "displacement" (3 components), binary appended raw data.
// Points are reference positions; apply Warp By Vector on displacement.
void write_vtu(std::ostream& out, const std::vector<double>& x, const std::vector<double>& y,
               const std::vector<double>& z, const std::vector<float>& damage,
               const std::vector<float>& displacement_xyz);

// A .pvd collection so ParaView opens a snapshot series as one time-dependent dataset.
void write_pvd(std::ostream& out, const std::vector<std::pair<double, std::string>>& time_and_file);

// Header: step,time_s,stage,broken_bonds,<obs>_displacement_m,<obs>_force_N,...
void write_curve_csv(std::ostream& out, const std::vector<Observable>& observables,
                     const std::vector<CurvePoint>& curve);

// id,x_m,y_m,z_m,ux_m,uy_m,uz_m,damage
void write_particles_csv(std::ostream& out, const ParticleState& state);

}  // namespace peridyn
