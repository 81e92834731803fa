#include "tribo/control/axis_session.hpp"

#include <cmath>

#include "tribo/common/time.hpp"

namespace tribo::control {

AxisSession::AxisSession(unsigned axis, const AxisConfig& core, const ProfileSet& model,
                         const SupervisorConfig& supervision, const EnvelopeLimits& limits, const Trajectory& reference,
                         const SessionConfig& config)
    : axis_(axis), core_(core, model), supervisor_(supervision), envelope_(limits), reference_(reference),
      config_(config), auto_start_(supervision.auto_start()), have_profile_(!model.forward.empty()) {}

// RT-safe: arithmetic, the supervisor's and the core's steps.
SessionStep AxisSession::step(const SessionSample& s) noexcept {
  SessionStep r;
  PlantSupervisor::Decision d = supervisor_.on_sample(s.source, s.seq, s.sample_time_ns, s.arrival_ns);
  if (d.started) {
    const bool same_plant = driven_before_ && s.source == driven_source_;
    if (driven_before_ || !auto_start_) {
      core_.start(config_.observer_on_enable == OnEnable::reset, same_plant ? last_driven_force_n_ : s.applied_force_n);
    }
    if (!driven_before_ || s.source != driven_source_) {
      origin_ns_ = s.sample_time_ns - static_cast<std::int64_t>(t_ref_s_ * 1e9);
      r.origin_changed = true;
    }
    driven_before_ = true;
    driven_source_ = s.source;
  }
  r.in_control = s.command_source == own_id_;
  if (config_.standby() && !r.in_control) {
    if (s.followed_origin_ns != 0) origin_ns_ = s.followed_origin_ns;
    core_.adopt_c_hat(s.followed_c_hat);
  }
  CycleInput& in = r.in;
  in.seq = s.seq;
  in.sample_time_ns = s.sample_time_ns;
  in.position_m = s.position_m;
  in.velocity_mps = s.velocity_mps;
  in.applied_force_n = s.applied_force_n;
  if (d.drive) t_ref_s_ = ns_to_s(s.sample_time_ns - origin_ns_);
  const Setpoint ref = reference_.at(t_ref_s_, axis_);
  in.setpoint_m = ref.position_m;
  in.setpoint_velocity_mps = ref.velocity_mps;
  in.setpoint_acceleration_mps2 = ref.acceleration_mps2;
  // The envelope, every sample: a driven axis outside it stops at this very sample; an enable waits until the
  // axis is back inside. A state that is not finite is the core's to refuse (zero force for that sample,
  // input_valid = false); it keeps an enable waiting (the check is not inside) but is not reported as a limit.
  r.envelope = envelope_.check(in.position_m, in.velocity_mps, in.setpoint_m);
  last_check_ = r.envelope;
  const bool finite = std::isfinite(in.position_m) && std::isfinite(in.velocity_mps);
  std::uint32_t trip = d.drive && finite ? r.envelope.fault : 0;
  // Someone else's commands move the table while we believe we drive it: stop, do not fight for the plant. A
  // peer (a controller of this machine: our hot standby) is applied only while we are silent, and when we write
  // again the plant takes ours (its ownership strength is below ours), so the standby never counts; nor, for the
  // active one, does the standby that covered a stall of ours (tripping on it left the table undriven: the active
  // latched, the standby held off by the active's zero commands; the stall injector's run of 2026-12-22).
  const bool foreign = s.command_source != 0 && s.command_source != own_id_ && !s.command_source_is_peer;
  foreign_run_ = d.drive && !config_.standby() && foreign ? foreign_run_ + 1 : 0;
  if (foreign_run_ >= kForeignSamples) trip |= kFaultForeignWriter;
  if (d.drive && trip == 0) {
    r.out = core_.step(in);
    if (r.out.observer_reset) trip |= kFaultObserver;
  }
  if (trip != 0) {
    supervisor_.trip(trip);
    d.drive = false;
    r.out = CycleOutput{};
    foreign_run_ = 0;
  }
  if (!d.drive) r.out.c_hat = core_.c_hat();  // safe action: zero force, enable = false
  r.trip = trip;
  r.drive = d.drive;
  r.enable = d.drive && r.out.input_valid;
  if (d.drive) last_driven_force_n_ = r.out.command_n;
  fill_row(r, s);
  return r;
}

// RT-safe.
void AxisSession::fill_row(SessionStep& r, const SessionSample& s) const noexcept {
  AxisRow& row = r.row;
  row.axis = axis_;
  row.scheme = core_.config().scheme;
  row.setpoint_m = r.in.setpoint_m;
  row.position_m = r.in.position_m;
  row.velocity_mps = r.in.velocity_mps;
  row.error_m = r.in.position_m - r.in.setpoint_m;
  row.pd_force_n = r.out.pd_force_n;
  row.friction_estimate_n = r.out.friction_estimate_n;
  row.compensation_n = r.out.compensation_n;
  row.command_n = r.out.command_n;
  row.c_hat = r.out.c_hat;
  row.applied_force_n = r.in.applied_force_n;
  row.true_friction_n = s.true_friction_n;
  row.true_position_m = s.true_position_m;
  row.saturated = r.out.saturated;
  row.input_valid = r.out.input_valid;
  row.plant_command_latency_ns = s.command_latency_ns;
  row.plant_commands_missed = s.commands_missed;
  row.plant_fault_flags = s.plant_fault_flags;
  switch (supervisor_.state()) {
    case LinkState::waiting: row.state = ControllerState::waiting; break;
    case LinkState::active:
      row.state = config_.standby() && !r.in_control ? ControllerState::standby : ControllerState::active;
      break;
    case LinkState::latched: row.state = ControllerState::latched; break;
  }
  row.faults = supervisor_.faults();
  row.consistent_samples = supervisor_.consistent_run();
  row.in_control = r.in_control;
  row.config_revision = config_revision_;
  row.blending = r.out.blending;
}

}  // namespace tribo::control
