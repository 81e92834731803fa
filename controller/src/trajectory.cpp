#include "tribo/control/trajectory.hpp"

#include <algorithm>
#include <cmath>

namespace tribo::control {

namespace {
constexpr double kPi = 3.14159265358979323846;
}

double SquareWave::at(double t_s) const noexcept {
  const double phase = std::fmod(t_s, period_s);
  return (phase < 0.5 * period_s && phase >= 0.0) ? high_m : low_m;
}

double Trajectory::circle_angle(double t_s) const noexcept {
  const double w = feed_mps / radius_m;
  if (t_s <= 0.0) return kPi;
  if (t_s < lead_in_s) return kPi + 0.5 * w * t_s * t_s / lead_in_s;
  return kPi + w * (t_s - 0.5 * lead_in_s);
}

double Trajectory::revolution_s() const noexcept { return 2.0 * kPi * radius_m / feed_mps; }

namespace {
// One trapezoidal stroke over distance d >= 0, t after its start: (position along it, speed, acceleration).
Setpoint stroke(double d, double v, double a, double t) noexcept {
  const double ta = std::min(v / a, std::sqrt(d / a));  // accelerating (a triangle where d < v^2 / a)
  const double vp = a * ta, tc = (d - vp * ta) / vp;     // the peak speed; cruising
  const double tm = 2.0 * ta + tc;
  Setpoint s;
  if (t <= 0.0) return s;
  if (t < ta) {
    s = {0.5 * a * t * t, a * t, a};
  } else if (t < ta + tc) {
    s = {0.5 * a * ta * ta + vp * (t - ta), vp, 0.0};
  } else if (t < tm) {
    const double left = tm - t;
    s = {d - 0.5 * a * left * left, a * left, -a};
  } else {
    s.position_m = d;
  }
  return s;
}
}  // namespace



// RT-safe: pure arithmetic.
Setpoint Trajectory::at(double t_s, unsigned axis) const noexcept {
  Setpoint s;
  const double low = levels.low_m, span = levels.high_m - levels.low_m;
  switch (shape) {
    case Shape::square:
      s.position_m = levels.at(t_s);
      break;
    case Shape::sine: {
      if (t_s <= 0.0) {
        s.position_m = low;
        break;
      }
      const double w = 2.0 * kPi / levels.period_s;
      s.position_m = low + 0.5 * span * (1.0 - std::cos(w * t_s));
      s.velocity_mps = 0.5 * span * w * std::sin(w * t_s);
      s.acceleration_mps2 = 0.5 * span * w * w * std::cos(w * t_s);
      break;
    }
    case Shape::move: {
      if (t_s <= 0.0) {
        s.position_m = low;
        break;
      }
      const double phase = std::fmod(t_s, levels.period_s), half = 0.5 * levels.period_s;
      const bool out = phase < half;  // low to high, else back
      const Setpoint along = stroke(std::fabs(span), move_speed_mps, move_accel_mps2, out ? phase : phase - half);
      const double sign = (out ? 1.0 : -1.0) * (span >= 0.0 ? 1.0 : -1.0);
      s.position_m = (out ? low : levels.high_m) + sign * along.position_m;
      s.velocity_mps = sign * along.velocity_mps;
      s.acceleration_mps2 = sign * along.acceleration_mps2;
      break;
    }
    case Shape::circle: {
      const double w = feed_mps / radius_m;
      const double theta = circle_angle(t_s);
      double rate = 0.0, accel = 0.0;  // theta', theta''
      if (t_s > 0.0 && t_s < lead_in_s) {
        rate = w * t_s / lead_in_s;
        accel = w / lead_in_s;
      } else if (t_s >= lead_in_s) {
        rate = w;
      }
      const double c = std::cos(theta), sn = std::sin(theta), r = radius_m;
      if (axis % 2 == 0) {  // X, centre low + R
        s.position_m = low + r + r * c;
        s.velocity_mps = -r * sn * rate;
        s.acceleration_mps2 = -r * c * rate * rate - r * sn * accel;
      } else {  // Y, centre low
        s.position_m = low + r * sn;
        s.velocity_mps = r * c * rate;
        s.acceleration_mps2 = -r * sn * rate * rate + r * c * accel;
      }
      break;
    }
  }
  return s;
}

}  // namespace tribo::control
