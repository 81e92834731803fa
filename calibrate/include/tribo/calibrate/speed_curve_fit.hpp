#pragma once
// The friction map's speed curve from constant-speed runs (issue 27, the speed sweep's analysis; as feed-drive
// identification does it, Erkorkmaz and Altintas 2001). At constant speed the table does not accelerate, so the
// motor's mean force over a run is the friction, averaged over the positions the run crossed:
//   F(v) = F0 s(v) + b v = A + B exp(-(v / v_s)^2) + b v,   A = F0 r,  B = F0 (1 - r)
// (common/friction_map.hpp), with F0 the profile's mean level where sliding starts. One direction's runs at several
// speeds give it: for a fixed v_s the model is linear in (A, B, b), so the fit solves that least-squares problem on
// a log grid of v_s and refines the best by golden section; the standard errors are from the Jacobian at the optimum
// (sigma^2 (J^T J)^-1, sigma^2 the residual variance), r's by the delta method. Setup/non-RT: allocates.
#include <string>
#include <vector>

#include "tribo/common/friction_map.hpp"

namespace tribo::calibrate {

struct SpeedPoint {
  double speed_mps = 0.0;  // > 0: the run's mean speed
  double force_n = 0.0;    // its mean force (the friction), N
};

struct SpeedCurveFit {
  SpeedCurve curve;          // r, v_s and b (b in newtons per m/s: the map's unit at c = 1)
  double level_n = 0.0;      // F0
  // Standard errors of r, v_s, b, F0; and the RMS residual of the fit, N.
  double sliding_ratio_se = 0.0, stribeck_speed_se_mps = 0.0, viscous_se_n_s_per_m = 0.0, level_se_n = 0.0;
  double rms_residual_n = 0.0;
  // v_s sits on an edge of its search: -1 the lower (half the slowest run: the dip lies below the runs, v_s is at
  // most that), +1 the upper (the fastest run: at least that); 0 inside it, or without a dip.
  int stribeck_at_edge = 0;
  // v_s from the stick-slip of the runs that did not slide steadily, over that many speed bins (speed_sweep.hpp,
  // fit_sweep_runs); 0: from the steady runs.
  int slip_points = 0;
};

// Non-RT. At least 5 points at distinct speeds, spread over the Stribeck region and beyond (the fit cannot tell v_s
// from points all below or all above it). v_s is searched over [v_min, v_max] of the grid. level_n > 0 (the mean of
// the profile the controller uses, over the runs' window): where the runs do not resolve the dip (it lies below the
// slowest run that slid steadily, or they show none), F0 is taken as that level and the fit is of the rest
// (F - F0 e = F0 r (1 - e) + b v, e = exp(-(v / v_s)^2): linear in F0 r and b), so r is the sliding level at speed
// over the profile's. Throws std::invalid_argument saying what to fix (too few points, a non-positive speed, a
// non-finite value, no positive level).
SpeedCurveFit fit_speed_curve(const std::vector<SpeedPoint>& points, double level_n = 0.0, double v_min_mps = 1e-4,
                              double v_max_mps = 1.0);

// Non-RT. One curve for the controller from the two directions' fits (the profile carries the direction): the mean
// ratio and viscous term, the geometric mean Stribeck speed (the one direction's where the other has no dip).
SpeedCurve mean_of_directions(const SpeedCurveFit& forward, const SpeedCurveFit& backward);

}  // namespace tribo::calibrate
