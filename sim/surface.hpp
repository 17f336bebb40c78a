#pragma once
// The static surface (docs/model.md, "Start and static state").

#include "sim/particles.hpp"

namespace grainflow::sim {

// h_s: the mean over the columns of width d of the highest particle top
// (y + d_i/2, with d_i/2 = Particles::radius, measured from the bottom at
// y = bottom_y) in that column. An empty column counts as 0 [choice];
// columns are the flow cells' columns.
double surface_height(const Particles&, double bottom_y, double d, int columns);

// Ybar = floor(h_s / d)
int surface_row(double h_s, double d);

}  // namespace grainflow::sim
