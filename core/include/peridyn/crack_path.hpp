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
    double max_abs_x_m = 0;  // largest |x| of the centroid line
    double top_y_m = 0;      // highest band holding damaged particles
};

// Bands of height `band` from y_start upward; a particle counts as cracked when
// its damage is at least `threshold`. The line starts within the first three
// bands and ends at the first two consecutive bands with no cracked particle.
CrackPath trace_crack(const ParticleState& state, double y_start, double band, double threshold,
                      double fit_length);

// Mode mixity at the tip of a straight pre-crack on the plane x = 0 that runs
// in +y up to y = tip: the mean displacement jump across the plane over the
// particle pairs facing each other (x = -h/2 and +h/2, same y and z) within
// `depth` below the tip. opening = [u_x], sliding = [u_y] (right minus left).
// Near a crack tip the jumps grow as K_I and K_II, so sliding / opening
// estimates K_II / K_I.
struct NotchTipMixity {
    double opening_m = 0, sliding_m = 0;
    int pairs = 0;
    double ratio() const { return opening_m != 0 ? sliding_m / opening_m : 0.0; }
};
NotchTipMixity notch_tip_mixity(const ParticleState& state, double tip_y, double spacing,
                                double depth);

// Kink angle of the maximum tangential stress criterion (Erdogan & Sih) for
// K_II / K_I = r: theta = 2 atan((1 - sqrt(1 + 8 r^2)) / (4 r)), degrees,
// measured from the crack's own direction; 0 for pure mode I, -70.53 deg for
// pure mode II (r -> infinity). Its sign is opposite to r's.
double mts_kink_angle_deg(double kii_over_ki);

}  // namespace peridyn
