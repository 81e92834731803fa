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
//  - move:   a machine's point-to-point stroke: from low to high at the start of each period and back at its half,
//            each a trapezoidal velocity move, accelerating at move_accel_mps2 to move_speed_mps (or a triangle
//            where the distance is too short to reach it), cruising, decelerating to rest, then dwelling.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

#include "tribo/common/param_registry.hpp"

namespace tribo::control {

// Square wave reference (section 4): high for the first half of each period, low for the second.
struct SquareWave {
  double low_m = 0.0;
  double high_m = 1.1;
  double period_s = 4.0;

  // RT-safe. t_s: time since the reference started, s.
  double at(double t_s) const noexcept;

  static param::Section<SquareWave> param_specs() {
    using W = SquareWave;
    return {
        param::number(&W::low_m, "low_m", "m", -1e3, 1e3,
            "square wave and sine: low level; circle: where both axes start (the circle's 180 deg point)"),
        param::number(&W::high_m, "high_m", "m", -1e3, 1e3, "square wave and sine: high level"),
        param::number(&W::period_s, "period_s", "s", 1e-3, 1e5, "square wave and sine: period"),
    };
  }
};

enum class Shape : std::uint8_t { square, sine, circle, move };
constexpr std::array<const char*, 4> choice_names(Shape) { return {"square", "sine", "circle", "move"}; }

struct Setpoint {
  double position_m = 0.0;
  double velocity_mps = 0.0;
  double acceleration_mps2 = 0.0;
};

// The reference section of the parameters.
struct Trajectory {
  Shape shape = Shape::square;
  SquareWave levels;             // low, high and period: the square wave's, the sine's and the moves'; low: the
                                 // circle's start
  double radius_m = 0.05;        // circle
  double feed_mps = 1.0 / 30.0;  // circle: path speed after the lead-in (2 m/min)
  double lead_in_s = 1.0;        // circle: time to reach the feed from rest
  double move_speed_mps = 0.05;  // move: cruise speed
  double move_accel_mps2 = 1.0;  // move: acceleration and deceleration

  static param::Section<Trajectory> param_specs() {
    using T = Trajectory;
    return param::Section<T>{
        param::choice(&T::shape, "shape",
            "square: the paper's; sine: low to high and back once per period; circle: the ISO 230-4 circular "
            "test, axes 2k and 2k+1 as X and Y; move: low to high at the start of each period and back at its half, "
            "each a trapezoidal velocity stroke")}
        .with(&T::levels, SquareWave::param_specs())
        .add(param::number(&T::radius_m, "radius_m", "m", 1e-4, 10.0, "circle: radius"))
        .add(param::number(&T::feed_mps, "feed_mps", "m/s", 1e-5, 10.0, "circle: path speed (feed)"))
        .add(param::number(&T::lead_in_s, "lead_in_s", "s", 0.0, 100.0,
            "circle: the feed ramps up from rest over this time (constant angular acceleration)"))
        .add(param::number(&T::move_speed_mps, "move_speed_mps", "m/s", 1e-6, 100.0, "move: cruise speed"))
        .add(param::number(&T::move_accel_mps2, "move_accel_mps2", "m/s^2", 1e-4, 1e4,
            "move: acceleration and deceleration of each stroke"));
  }

  // RT-safe: pure arithmetic. t_s: time since the reference started (before 0: where it starts, at rest).
  Setpoint at(double t_s, unsigned axis) const noexcept;
  // The circle's angle theta(t), rad (unwrapped; pi at the start). RT-safe.
  double circle_angle(double t_s) const noexcept;
  // Time for one revolution at the feed, s (circle).
  double revolution_s() const noexcept;
  // Duration of one stroke from low to high, s (move). Inline: the registry's validation asks it.
  double move_s() const noexcept {
    const double d = std::fabs(levels.high_m - levels.low_m), v = move_speed_mps, a = move_accel_mps2;
    const double ta = std::min(v / a, std::sqrt(d / a)), vp = a * ta;
    return 2.0 * ta + (d - vp * ta) / vp;
  }
};

}  // namespace tribo::control
