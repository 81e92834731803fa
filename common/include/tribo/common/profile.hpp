#pragma once
// Friction profiles f_s(x) (paper, section 2 and Figure 5): piecewise constant over equal segments,
// repeating with a period (the screw pitch on a real table, 1 m in the paper's simulation).
#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

namespace tribo {

class FrictionProfile {
 public:
  FrictionProfile() = default;
  // Setup: validates (period > 0, at least one segment, every value positive and finite) and throws
  // std::invalid_argument saying what to fix.
  FrictionProfile(double period_m, double origin_m, std::vector<double> values_n);

  // RT-safe: no allocation, no locks, no syscalls.
  double at(double x_m) const noexcept { return value_of_segment(segment_index(x_m)); }
  // Unbounded segment index: floor((x - origin) / segment length). RT-safe.
  std::int64_t segment_index(double x_m) const noexcept;
  // Value of an unbounded segment index, taken modulo the segment count. RT-safe.
  double value_of_segment(std::int64_t index) const noexcept;
  // Start of an unbounded segment index, m. RT-safe.
  double segment_start_m(std::int64_t index) const noexcept {
    return origin_m_ + static_cast<double>(index) * segment_m_;
  }

  bool empty() const noexcept { return values_n_.empty(); }
  double period_m() const noexcept { return period_m_; }
  double origin_m() const noexcept { return origin_m_; }
  double segment_m() const noexcept { return segment_m_; }
  const std::vector<double>& values_n() const noexcept { return values_n_; }
  double mean_n() const noexcept;

 private:
  double period_m_ = 0.0;
  double origin_m_ = 0.0;
  double segment_m_ = 0.0;
  std::vector<double> values_n_;
};

// Forward and backward profiles (end of section 3). A symmetric set holds the same values in both.
struct ProfileSet {
  FrictionProfile forward;
  FrictionProfile backward;
  bool asymmetric = false;

  static ProfileSet symmetric(FrictionProfile p) { return ProfileSet{p, p, false}; }
  // f_s for motion in the direction of `direction` (> 0: +x, < 0: -x; 0 counts as +x). RT-safe.
  double at(double x_m, double direction) const noexcept {
    return direction < 0.0 ? backward.at(x_m) : forward.at(x_m);
  }
};

// The paper's scenario (section 4): `segments` equal segments over `period_m`, each value drawn uniformly in
// [min_n, max_n] from `seed`. The generator is a splitmix64 written out here so that the profile is the same
// for a seed on every platform and library.
ProfileSet paper_profile(std::uint64_t seed, int segments = 100, double period_m = 1.0, double min_n = 30.0,
                         double max_n = 80.0);

// The realistic ballscrew (docs/calibration.md): a smooth profile repeating with the
// screw pitch, f(x) = level (1 + sum_h ripple / 2^(h-1) cos(2 pi h x / pitch + phase_h)), h = 1..harmonics, with
// its own level and higher-harmonic phases backward, phases drawn from `seed`; each of `segments` equal segments
// holds the profile's mean over it.
struct BallscrewProfileSpec {
  std::uint64_t seed = 1;
  double pitch_m = 0.005;
  int segments = 500;
  double forward_n = 60.0;
  double backward_n = 52.0;
  double ripple = 0.15;
  int harmonics = 4;
};
ProfileSet ballscrew_profile(const BallscrewProfileSpec& spec);

// Profile files: CSV, one row per segment (docs/usage.md, "Profile files").
//   # period_m: 1.0           optional header; when present the rows must span exactly one period
//   x_m,forward_n[,backward_n]
//   0.00,52.3[,49.0]
// Rows start at the origin and are evenly spaced; values are positive finite newtons.
// Throws std::invalid_argument naming the file and line of the first problem.
ProfileSet parse_profile_csv(std::istream& in, const std::string& source_name);
ProfileSet load_profile_csv(const std::string& path);
void write_profile_csv(std::ostream& out, const ProfileSet& profiles);

}  // namespace tribo
