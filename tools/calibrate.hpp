#pragma once
// `tribo calibrate breakaway`, `pitch`, `speed` and `identify`: the paper's measurements (section 2), the friction
// map's speed sweep (docs/friction-map.md) and the axis's identification (docs/tuning.md) through the plant
// interface (common/plant_interface.hpp): over DDS, as the controller sees the plant, so they run against the
// plant-sim or the drive bridge; `--offline` against the plant emulator on a virtual clock instead. They write
// into --out: the raw measurements as they come (breakaway.csv, pitch_runs.csv), the result (profile.csv,
// pitch.json), a summary (calibration.json) and plots.
#include <optional>
#include <string>
#include <vector>

namespace tribo::calibrate_tool {

struct Options {
  std::vector<std::string> config_files;  // --config, repeatable: a scenario, then overlays
  std::vector<std::string> sets;
  std::string qos;
  std::string secure_dir;  // DDS-Security key directory (role 'calibrate'), empty = off
  std::string out_dir = "runs/calibrate";
  bool offline = false;
  bool publish = true;
  int axis = 0;
  std::optional<double> start_m;       // default: where the table is
  double period_m = 0.0;        // default: drive.pitch_m (the configured screw lead)
  double force_limit_n = 0.0;   // default: controller.force_limit_n
  double motion_threshold_m = 2e-6;
  double step_hold_s = 0.0;  // breakaway: > 0, a staircase of steps held this long (a contact with presliding)
  std::optional<double> travel_min_m;  // default: plant.travel_min_m / plant.travel_max_m
  std::optional<double> travel_max_m;
  // breakaway
  int positions = 50;
  int repeats = 3;
  double ramp_n_per_s = 40.0;
  double creep_speed_mps = 0.0;  // 0: a segment in 0.2 s, at least 5 mm/s
  double move_timeout_s = 2.0;   // at least 10 segments at the creep speed
  // pitch
  double distance_m = 0.05;
  double drive_n = 0.0;
  double damping_n_s_per_m = -1.0;
  double target_speed_mps = 0.025;
  // speed (the speed sweep): --speeds runs each way, log-spaced from --speed-min to --speed-max, over a window of
  // --window around --start (or where the table is)
  double speed_min_mps = 0.002;
  double speed_max_mps = 0.0;  // 0: 0.8 x controller.max_speed_mps, at most 0.3 m/s
  int speed_count = 12;
  double window_m = 0.02;
  double accel_mps2 = 0.5;
  double bandwidth_hz = 16.0;
  // identify: a multisine of --lines lines from --lo to --hi Hz, --excitation N at its peak (0: 10 % of the force
  // limit), added to the controller's PD over --periods seconds at --speed (uses accel_mps2 for the ramps)
  double identify_speed_mps = 0.02;
  int identify_periods = 7;
  double excitation_n = 0.0;
  double lo_hz = 10.0, hi_hz = 0.0;  // 0: 0.45 / rt.period_s; below 10 Hz friction's position ripple (a spring
                                    // of dF / dx) and the encoder bend the response
  int lines = 80;
};

int run_breakaway(const Options& options);
int run_pitch(const Options& options);
int run_speed(const Options& options);     // tools/calibrate_speed.cpp
int run_identify(const Options& options);  // tools/calibrate_identify.cpp

}  // namespace tribo::calibrate_tool
