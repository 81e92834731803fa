#include "tribo/control/observer.hpp"

#include <stdexcept>
#include <string>

namespace tribo::control {

FrictionObserver::FrictionObserver(const ObserverParams& params, FrictionShape shape)
    : params_(params), shape_(std::move(shape)), c_hat_(params.c_hat_initial) {
  if (!(params.k > 0.0 && std::isfinite(params.k))) throw std::invalid_argument("observer: k must be > 0");
  if (!(params.mu >= 1.0 && std::isfinite(params.mu))) {
    throw std::invalid_argument("observer: mu must be >= 1 (|v|^(mu-1) is unbounded at rest otherwise)");
  }
  if (!(params.mass_kg > 0.0 && std::isfinite(params.mass_kg))) throw std::invalid_argument("observer: mass must be > 0");
  if (!(params.c_hat_min <= params.c_hat_max)) {
    throw std::invalid_argument("observer: the range of c^ must be ordered (c_hat_min <= c_hat_max)");
  }
  if (!(std::isfinite(params.c_hat_initial) && params.c_hat_initial >= params.c_hat_min &&
        params.c_hat_initial <= params.c_hat_max)) {
    throw std::invalid_argument("observer: initial c^ must be finite and within its range [" +
                                std::to_string(params.c_hat_min) + ", " + std::to_string(params.c_hat_max) + "]");
  }
}

// RT-safe.
double FrictionObserver::update(double x_m, double v_mps, double w_n, double dt_s) noexcept {
  residual_n_ = 0.0;
  if (primed_) {
    const double v_bar = 0.5 * (v_prev_mps_ + v_mps);
    const double x_bar = 0.5 * (x_prev_m_ + x_m);
    const double s = sgn(v_bar);
    const double gain = params_.k * params_.mu * power(std::fabs(v_bar), params_.mu - 1.0) / params_.mass_kg;
    const double f = shape_.at(x_bar, s, std::fabs(v_bar));
    const double a_dt = dt_s * gain * f;
    if (a_dt > 1e-9) {
      // The Euler step's increment is a dt (c_obs - c^).
      const double euler_step = speed_term(v_prev_mps_) - speed_term(v_mps) + dt_s * gain * s * w_n - a_dt * c_hat_;
      residual_n_ = f * euler_step / a_dt;
    }
    if (params_.update == ObserverUpdate::exact && a_dt > 1e-9) {
      // Take 1 - exp(-a dt) of the way to c_obs instead of a dt.
      const double c_obs = c_hat_ + residual_n_ / f;
      c_hat_ += -std::expm1(-a_dt) * (c_obs - c_hat_);
      z_ = c_hat_ + speed_term(v_mps);  // eq. (7) holds by construction
    } else {
      z_ += dt_s * gain * s * (w_n - c_hat_ * s * f);  // eq. (8)
      c_hat_ = z_ - speed_term(v_mps);                 // eq. (7)
    }
  } else {
    z_ = c_hat_ + speed_term(v_mps);  // so that eq. (7) gives the current c^
    primed_ = true;
  }
  x_prev_m_ = x_m;
  v_prev_mps_ = v_mps;
  if (!(std::isfinite(c_hat_) && std::isfinite(z_))) {
    reset(params_.c_hat_initial);
    residual_n_ = 0.0;
    ++resets_;
  } else if (c_hat_ < params_.c_hat_min || c_hat_ > params_.c_hat_max) {
    c_hat_ = std::clamp(c_hat_, params_.c_hat_min, params_.c_hat_max);  // the projection
    z_ = c_hat_ + speed_term(v_mps);
  }
  return c_hat_;
}

}  // namespace tribo::control
