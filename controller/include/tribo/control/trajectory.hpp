#pragma once
// The reference x_d(t) of each axis, with its velocity and acceleration (the PD law's feedforward, pd.hpp).
//  - square: the paper's (section 4): high for the first half of each period, low for the second; x_d' = 0.
//  - sine:   from low to high and back once per period, starting at rest at low:
//              x_d = low + (high - low) (1 - cos(2 pi t / T)) / 2.
//  - circle: the circular test machine tools are judged by (ISO 230-4, the ballbar test). Axes 2k and 2k+1 are
//            the X and Y of one circle of radius R, centre (low + R, low), run counter-clockwise from the angle
//            180 deg, the point (low, low) where the table starts; the feed F (path speed) ramps up from rest
//            with constant angular acceleration over the lead-in T_l, so that
//              theta(t) = pi + w t^2 / (2 T_l) for t < T_l,  pi + w (t - T_l / 2) after,  w = F / R,
//              X = cx + R cos theta,  Y = cy + R sin theta.
//            Each axis reverses (its friction changes sign) where the path crosses a quadrant: X at theta = k pi,
//            Y at theta = pi/2 + k pi.
#include <cstdint>
#include <optional>
#include <string>

namespace tribo::control {

// Square wave reference (section 4): high for the first half of each period, low for the second.
struct SquareWave {
  double low_m = 0.0;
  double high_m = 1.1;
  double period_s = 4.0;

  // RT-safe. t_s: time since the reference started, s.
  double at(double t_s) const noexcept;
};

enum class Shape : std::uint8_t { square, sine, circle };
const char* shape_name(Shape s) noexcept;
std::optional<Shape> shape_from_name(const std::string& name);

struct Setpoint {
  double position_m = 0.0;
  double velocity_mps = 0.0;
  double acceleration_mps2 = 0.0;
};

struct Trajectory {
  Shape shape = Shape::square;
  SquareWave levels;          // low, high and period: the square wave's and the sine's; low: the circle's start
  double radius_m = 0.05;     // circle
  double feed_mps = 0.0;      // circle: path speed after the lead-in
  double lead_in_s = 1.0;     // circle: time to reach the feed from rest

  // RT-safe: pure arithmetic. t_s: time since the reference started (before 0: where it starts, at rest).
  Setpoint at(double t_s, unsigned axis) const noexcept;
  // The circle's angle theta(t), rad (unwrapped; pi at the start). RT-safe.
  double circle_angle(double t_s) const noexcept;
  // Time for one revolution at the feed, s (circle).
  double revolution_s() const noexcept;
};

}  // namespace tribo::control
