#pragma once
// The circular test (ISO 230-4, the ballbar test) read from a record: axes X and Y of one tick paired by their
// plant sample time, the reference circle fitted to the setpoints, the path to the positions.
//   radial error e      |p - c_ref| - R_ref at each tick, outward positive (what a ballbar measures)
//   circular deviation  G of ISO 230-4: max - min of the path's radius about its own least-squares centre
//   quadrant glitch     at each axis reversal (X at 0 and 180 deg, Y at 90 and 270 deg), the peak of e - median(e)
//                       from 10 deg before the crossing to 30 deg after it (where the stuck axis lags), signed;
//                       its width the angle over which it stays beyond half its height around the peak (a CNC's
//                       reversal compensation is judged by both: a narrow spike is filtered by the part, a wide one
//                       is a form error)
// Evaluated over the last whole revolution that starts at least 90 deg after the reference started (the lead-in
// arc, outside the evaluation as in ISO 230-4). Pure: the record in, numbers out.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "tribo/monitor/record.hpp"

namespace tribo::monitor {

struct Circle {
  double cx_m = 0.0;
  double cy_m = 0.0;
  double r_m = 0.0;
  double rms_residual_m = 0.0;  // RMS of |p - c| - r over the points fitted
};

// The algebraic least-squares circle (Kasa) through the points, as a linear least-squares problem solved by
// Eigen's column-pivoting QR; nullopt for fewer than three points or points on a line.
std::optional<Circle> fit_circle(const std::vector<double>& x, const std::vector<double>& y);

struct QuadrantGlitch {
  double angle_deg = 0.0;   // 0, 90, 180 or 270: where the path crosses the quadrant
  std::uint32_t axis = 0;   // the axis that reverses there
  double height_m = 0.0;    // signed peak of e - median(e) in the window
  double width_deg = 0.0;   // full width at half height around the peak, within the window (0: no glitch)
};

struct CircleTest {
  Circle reference;
  Circle path;
  double circular_deviation_m = 0.0;
  double radial_error_min_m = 0.0;
  double radial_error_max_m = 0.0;
  double radial_error_median_m = 0.0;
  std::vector<QuadrantGlitch> glitches;   // in path order
  double glitch_max_m = 0.0;              // max |height|
  double glitch_mean_m = 0.0;             // mean |height|
  std::vector<double> polar_angle_deg;    // the evaluated revolution, every `polar_step_deg` (0 .. 360)
  std::vector<double> polar_error_m;
  double revolution_start_s = 0.0;        // time_s of the evaluated revolution
  double revolution_end_s = 0.0;
};

// rows: a whole record (any axes, interleaved). nullopt with `why` set when the record holds no circle of
// axes x_axis and y_axis (their setpoints not on one circle, or less than a revolution after the lead-in).
std::optional<CircleTest> circle_test(const std::vector<RecordRow>& rows, std::string& why, std::uint32_t x_axis = 0,
                                      std::uint32_t y_axis = 1, double polar_step_deg = 0.5);

// The record as a ballbar on the table reads it: each row's position the table's own (true_position_m, which a
// simulated plant reports; on a two-mass axis read at its motor the encoder leads it by the screw's wind-up).
// nullopt where a row does not know it (a real plant's).
std::optional<std::vector<RecordRow>> rows_at_table(const std::vector<RecordRow>& rows);

// summary.json's "circle": the figures in um, the glitches, and the fitted circles.
nlohmann::json circle_json(const CircleTest& test);
// The polar plot's data: angle_deg, radial_error_um per line, with a header.
void write_polar_csv(const std::string& path, const CircleTest& test);
// A gnuplot script drawing each (csv, title) as a ballbar plot into `png`: the reference circle in the middle of
// a radial scale of +-limit_um, the radial error about it.
struct PolarTrace {
  std::string csv;
  std::string title;
};
// The radial scale for errors up to worst_um: 1, 2 or 5 times a power of ten, 10 % beyond the worst.
double polar_scale_um(double worst_um);
std::string polar_plot(const std::string& png, const std::string& title, const std::vector<PolarTrace>& traces,
                       double limit_um);

}  // namespace tribo::monitor
