#include "tribo/plant/emulator.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "tribo/common/time.hpp"

namespace tribo::plant {

PlantEmulator::PlantEmulator(const EmulatorConfig& config, const ProfileSet& truth, double x0_m, std::int64_t t0_ns)
    : config_(config),
      table_(config.table, truth, x0_m),
      guard_(config.guard),
      t_ns_(t0_ns),
      last_sample_ns_(t0_ns),
      rng_state_(config.sensor.noise_seed) {
  if (!(config.period_s > 0.0)) throw std::invalid_argument("plant: period must be > 0");
  if (!(config.max_speed_mps > 0.0)) throw std::invalid_argument("plant: the overspeed trip must be > 0 m/s");
  if (!(config.sensor.encoder_resolution_m >= 0.0 && std::isfinite(config.sensor.encoder_resolution_m))) {
    throw std::invalid_argument("plant: encoder resolution must be >= 0");
  }
  if (!(config.sensor.position_noise_m >= 0.0 && std::isfinite(config.sensor.position_noise_m))) {
    throw std::invalid_argument("plant: position noise must be >= 0");
  }
  last_measured_m_ = measure(x0_m);
}

// RT-safe.
double PlantEmulator::gaussian() noexcept {
  if (have_spare_) {
    have_spare_ = false;
    return spare_gaussian_;
  }
  auto uniform = [this] {  // splitmix64, in (0, 1]
    std::uint64_t z = (rng_state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return (static_cast<double>(z >> 11) + 1.0) * 0x1.0p-53;
  };
  const double r = std::sqrt(-2.0 * std::log(uniform()));
  const double phi = 2.0 * M_PI * uniform();
  spare_gaussian_ = r * std::sin(phi);
  have_spare_ = true;
  return r * std::cos(phi);
}

// RT-safe.
double PlantEmulator::measure(double x_m) noexcept {
  const SensorConfig& s = config_.sensor;
  if (s.exact()) return x_m;
  double y = x_m + (s.position_noise_m > 0.0 ? s.position_noise_m * gaussian() : 0.0);
  if (s.encoder_resolution_m > 0.0) y = std::round(y / s.encoder_resolution_m) * s.encoder_resolution_m;
  return y;
}

// RT-safe.
void PlantEmulator::advance_to(std::int64_t t_ns) noexcept {
  if (t_ns <= t_ns_) return;
  const double dt_s = ns_to_s(t_ns - t_ns_);
  table_.advance(dt_s, guard_.force_n());
  impulse_n_s_ += guard_.force_n() * dt_s;
  t_ns_ = t_ns;
}

// RT-safe.
void PlantEmulator::clear_fault(std::int64_t t_ns) noexcept {
  advance_to(std::max(t_ns, t_ns_));
  guard_.clear_fault(next_seq_);
}

// RT-safe.
void PlantEmulator::hold(std::int64_t t_ns) noexcept {
  advance_to(std::max(t_ns, t_ns_));
  guard_.hold();
}

// RT-safe.
void PlantEmulator::expire_watchdog() noexcept {
  advance_to(std::max(watchdog_end_ns(), t_ns_));
  guard_.expire();
}

// RT-safe.
void PlantEmulator::command(const guard::CommandEvent& ev) noexcept {
  advance_to(std::max(ev.arrival_ns, t_ns_));
  guard_.command(ev, next_seq_);
}

// RT-safe.
PlantSample PlantEmulator::sample(std::int64_t t_ns) noexcept {
  advance_to(t_ns);
  PlantSample s;
  s.seq = next_seq_++;
  guard_.on_sample(s.seq);
  if (std::fabs(table_.velocity_mps()) > config_.max_speed_mps && !(guard_.fault_flags() & guard::kFaultOverspeed)) {
    guard_.latch(guard::kFaultOverspeed);
  }
  s.sample_time_ns = t_ns;
  const double span_s = ns_to_s(t_ns - last_sample_ns_);
  if (config_.sensor.exact()) {
    s.position_m = table_.position_m();
    s.velocity_mps = table_.velocity_mps();
  } else {
    s.position_m = measure(table_.position_m());
    s.velocity_mps = span_s > 0.0 ? (s.position_m - last_measured_m_) / span_s : 0.0;
    last_measured_m_ = s.position_m;
  }
  s.applied_force_n = span_s > 0.0 ? impulse_n_s_ / span_s : guard_.force_n();
  s.true_friction_n = table_.friction_force_n(guard_.force_n());
  s.true_position_m = table_.table_position_m();
  s.fault_flags = guard_.fault_flags();
  s.answered_seq = guard_.answered_seq();
  s.command_latency_ns = guard_.command_latency_ns();
  s.commands_missed = guard_.commands_missed();
  s.commands_rejected = guard_.commands_rejected();
  impulse_n_s_ = 0.0;
  last_sample_ns_ = t_ns;
  return s;
}

}  // namespace tribo::plant
