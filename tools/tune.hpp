#pragma once
// `tribo tune`: the position loop's PD gains for the axis the parameters describe (calibrate/tuning.hpp), at the
// highest bandwidth that keeps the margins asked on its sampled loop (on a two-mass axis with the notch whose loop
// amplifies a force on the table least), with what limited it; written as a
// configuration overlay the controller takes (tuned.yaml), with tune.json, bode.csv and bode.png, and the
// configured gains' margins on the same model beside them.
#include <optional>
#include <string>
#include <vector>

namespace tribo::tune_tool {

struct Options {
  std::vector<std::string> configs;
  std::vector<std::string> sets;
  std::string out_dir = "runs/tune";
  std::string model;              // identify.json of `tribo calibrate identify`: the axis from it, not plant.*
  std::optional<double> delay_us; // sample to command applied (default: the model's, else 100 us, about the live
                                  // loop's p99 here, docs/timing.md)
  double phase_margin_deg = 45.0;
  double gain_margin_db = 6.0;
  double noise_share = 0.05;      // one encoder count may move the command by this share of the force limit
  bool no_notch = false;          // a two-mass axis: the PD alone, no notch at its mode tried
  bool highest_bandwidth = false; // a two-mass axis: the notch of the highest bandwidth, not of the least amplification
};

int run(const Options& options);

}  // namespace tribo::tune_tool
