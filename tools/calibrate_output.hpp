#pragma once
// What `tribo calibrate` writes besides its summary: the raw measurements as they come, the repeats' spread, the
// gnuplot scripts of the paper's figures 2-4.
#include <cstddef>
#include <fstream>
#include <string>

#include "tribo/calibrate/breakaway.hpp"
#include "tribo/calibrate/pitch.hpp"

namespace tribo::calibrate_tool {

// Appends the scan's breakaways [written, upto) to breakaway.csv; written moves to upto.
void write_breakaway_rows(std::ofstream& csv, const calibrate::BreakawayScan& scan, std::size_t& written,
                          std::size_t upto);
// The largest standard deviation of the breakaway force over the repeats at one position, N.
struct Spread {
  double forward_n = 0.0;
  double backward_n = 0.0;
};
Spread worst_spread(const calibrate::BreakawayScan& scan, int positions);
// The true breakaway profile (scale times the profile), sampled finely over the measured period.
void write_true_breakaway(const std::string& path, const ProfileSet& measured, const ProfileSet& truth, double scale);

// gnuplot: Figure 4 (breakaway friction against position), from breakaway.csv, profile.csv and, with_truth,
// profile_true_breakaway.csv.
std::string profile_plot(bool with_truth);
// gnuplot: Figures 2 and 3 (velocity at constant voltage against time and position), from pitch_runs.csv.
std::string pitch_plot();

}  // namespace tribo::calibrate_tool
