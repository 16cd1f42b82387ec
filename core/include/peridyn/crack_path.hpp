// Where the crack went: a centroid line through the damaged particles.
#pragma once

#include <vector>

#include "peridyn/simulation.hpp"

namespace peridyn {

struct CrackPoint {
    double x_m = 0, y_m = 0;  // centroid of the damaged particles in one y band
    int particles = 0;
};

struct CrackPath {
    std::vector<CrackPoint> points;  // ascending y
    // Angle of the path from the +y axis (degrees, positive toward +x), fitted by
    // least squares to the points within `fit_length` above the start height.
    double angle_at_start_deg = 0;
    double max_abs_x_m = 0;   // largest |x| of the centroid line
    double top_y_m = 0;       // highest band holding damaged particles
};

// Bands of height `band` from y_start upward; a particle counts as cracked when
// its damage is at least `threshold`. The line starts within the first three
// bands and ends at the first two consecutive bands with no cracked particle.
CrackPath trace_crack(const ParticleState& state, double y_start, double band, double threshold,
                      double fit_length);

}  // namespace peridyn
