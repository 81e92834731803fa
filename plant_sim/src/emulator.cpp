#include "tribo/plant/emulator.hpp"

#include <algorithm>
#include <stdexcept>

namespace tribo::plant {

PlantEmulator::PlantEmulator(const EmulatorConfig& config, const ProfileSet& truth, double x0_m, std::int64_t t0_ns)
    : config_(config),
      table_(config.table, truth, x0_m),
      guard_(config.guard),
      t_ns_(t0_ns),
      last_sample_ns_(t0_ns) {
  if (!(config.period_s > 0.0)) throw std::invalid_argument("plant: period must be > 0");
}

// RT-safe.
void PlantEmulator::advance_to(std::int64_t t_ns) noexcept {
  if (t_ns <= t_ns_) return;
  const double dt_s = static_cast<double>(t_ns - t_ns_) * 1e-9;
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
void PlantEmulator::command(const CommandEvent& ev) noexcept {
  advance_to(std::max(ev.arrival_ns, t_ns_));
  guard_.command(ev, next_seq_);
}

// RT-safe.
PlantSample PlantEmulator::sample(std::int64_t t_ns) noexcept {
  advance_to(t_ns);
  PlantSample s;
  s.seq = next_seq_++;
  guard_.on_sample(s.seq);
  s.sample_time_ns = t_ns;
  s.position_m = table_.position_m();
  s.velocity_mps = table_.velocity_mps();
  const double span_s = static_cast<double>(t_ns - last_sample_ns_) * 1e-9;
  s.applied_force_n = span_s > 0.0 ? impulse_n_s_ / span_s : guard_.force_n();
  s.true_friction_n = table_.friction_force_n(guard_.force_n());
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
