#pragma once
// `tribo-sim --family N --seed S` (issue 27): tribo judged on a family of tables whose friction is not the paper's
// model, not on one scenario. Table i takes the paper's LuGre table (even i) or the LuGre ballscrew (odd i) and
// draws its friction map (common/friction_map.hpp) from the family: sliding-to-breakaway ratio 0.6-1.0, Stribeck
// speed 5-100 mm/s (log-uniform), viscous friction 0-20 N s/m, presliding travel 0.1-5 mm (log-uniform) or, one
// table in five, a rigid contact. Each table runs offline, its strokes trapezoidal moves, with no compensation, the
// constant scheme (at the scenario's gains and at the tuned ones), the paper's scheme and tribo's best (the robust
// preset with the table's friction map, its contact's presliding settings, its profile and the position loop's tuned
// gains; once true, once measured from scratch: the speed sweep's map, contact and profile, or a rigid paper table's
// profile by the breakaway ramps), and one table of the results (family.md, family.json) says where tribo's best
// wins and where it does not.
#include <cstdint>
#include <string>

#include "tribo/calibrate/speed_sweep.hpp"
#include "tribo/params/params.hpp"

namespace tribo::family {

struct Table {
  int index = 0;
  bool ballscrew = false;
  double sliding_ratio = 1.0;
  double stribeck_speed_mps = 0.01;
  double viscous_n_s_per_m = 0.0;
  double presliding_m = 0.0;  // 0: a rigid contact (the Coulomb table)
};

// Setup: the n tables of a seed (the same for the same seed).
std::vector<Table> draw(int n, std::uint64_t seed);
// Setup: the table's plant (its base scenario's file, then the drawn map). Throws std::invalid_argument.
Params plant_of(const Table& t);
// Setup: the speed sweep `tribo calibrate speed --offline --bandwidth 32` runs on a table: 12 speeds from 2 mm/s
// to 0.8 x the envelope's speed (at most 0.3 m/s) over 20 mm around the start, its loop at 32 Hz.
calibrate::SpeedSweepConfig sweep_config(const Params& table);
// Runs the family and writes family.md, family.json, family.csv (and family.png) into out_dir, with each table as
// a whole scenario with the constant scheme and with tribo's best as measured (table-N-constant.yaml,
// table-N-best.yaml: for a live run); prints the table. Returns 0.
int run(int n, std::uint64_t seed, const std::string& out_dir);

}  // namespace tribo::family
