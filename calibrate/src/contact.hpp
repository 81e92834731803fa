#pragma once
// The contact's bristle undone from a profile read at speed (contact.cpp; used by profile_from_runs).
#include <vector>

namespace tribo::calibrate {

// values: a direction's friction, the mean of each of its bins of one period, read sliding over it through a contact
// of presliding distance d_m (direction +1 forward, -1 backward); replaced by the level the contact slid towards
// in each bin. noise: the samples' noise in one harmonic of the bins' means (0: not known); d_m is the distance at
// level_n (0: at the values' mean). Setup/non-RT.
void undo_bristle(std::vector<double>& values, double period_m, double d_m, double direction, double noise,
                  double level_n);

}  // namespace tribo::calibrate
