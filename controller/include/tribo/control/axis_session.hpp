#pragma once
// One axis of the controller from sample to sample: the plant supervisor, the motion envelope, the control core
// and the policy between them, pure and single-threaded, so that unit tests drive it sample by sample. The node
// converts its axis of a MachineState into a SessionSample, calls step() and writes what it returns.
//
// The policy, per sample:
//  - start: the supervisor says when the axis may be driven. The very first plant taken on its own
//    (controller.start = auto) gets the law at once, as in the paper's experiment; every later start, and one an
//    operator enabled, slews from what the plant applies now (bumpless). After a transient of the same plant
//    (plant_loss = resume) it slews from the last command instead: the plant applied it until the loss.
//  - reference origin: a new plant (maybe on another host's clock) resumes the reference where it stopped; the
//    same plant after a transient keeps its timeline. Each axis's reference runs from its own origin.
//  - hot standby: while the plant applies another controller's commands, a standby follows that controller's
//    reference origin and its c^, so that a takeover is bumpless.
//  - trips: outside the envelope, another writer's commands applied for kForeignSamples driven samples, or an
//    observer reset: zero force now, latched until an enable (which the envelope refuses while outside).
#include <array>
#include <cstdint>
#include <limits>

#include "tribo/common/param_registry.hpp"
#include "tribo/common/profile.hpp"
#include "tribo/common/status_row.hpp"
#include "tribo/control/axis_controller.hpp"
#include "tribo/control/envelope.hpp"
#include "tribo/control/plant_supervisor.hpp"
#include "tribo/control/trajectory.hpp"

namespace tribo::control {

// Driven samples in a row with another writer's commands applied before the axis trips (kFaultForeignWriter).
inline constexpr std::uint32_t kForeignSamples = 5;

// controller.role: the plant applies the active controller's commands, and a hot standby's while it is silent.
enum class Role { active, standby };
constexpr std::array<const char*, 2> choice_names(Role) { return {"active", "standby"}; }
// controller.observer_on_enable: after an enable the observer keeps its c^, or restarts from c^0.
enum class OnEnable { resume, reset };
constexpr std::array<const char*, 2> choice_names(OnEnable) { return {"resume", "reset"}; }

struct SessionConfig {
  OnEnable observer_on_enable = OnEnable::resume;
  Role role = Role::active;

  bool standby() const noexcept { return role == Role::standby; }

  static param::Section<SessionConfig> param_specs() {
    using S = SessionConfig;
    return {
        param::choice(&S::observer_on_enable, "observer_on_enable",
            "after an enable the observer keeps its last c^ or restarts from controller.c_hat_initial"),
        param::choice(&S::role, "role",
            "active, or hot standby: both compute every cycle, the plant applies the active one's commands "
            "(DDS exclusive ownership) and the standby's when the active one stops"),
    };
  }
};

// One plant sample of this axis, as the node received it.
struct SessionSample {
  std::uint64_t source = 0;          // the DDS writer of the sample (which plant)
  std::uint64_t seq = 0;
  std::int64_t sample_time_ns = 0;   // plant clock
  std::int64_t arrival_ns = 0;       // controller clock
  double position_m = 0.0;
  double velocity_mps = 0.0;
  double applied_force_n = 0.0;
  std::uint64_t command_source = 0;  // whose commands the plant applied over the interval (0: none)
  // command_source announced itself as a controller of this machine (dds/announced.hpp): a hot standby that took
  // the plant while this one stalled, not a foreign writer; this one takes it back when its commands come again.
  bool command_source_is_peer = false;
  // A standby's view of the active controller (its published origin and status; 0 and NaN: not known).
  std::int64_t followed_origin_ns = 0;
  double followed_c_hat = std::numeric_limits<double>::quiet_NaN();
  // What the plant reports of this axis, passed on into the status row.
  double true_friction_n = kNotKnown;
  double true_position_m = kNotKnown;
  std::int64_t command_latency_ns = kNotMeasuredNs;
  std::uint64_t commands_missed = 0;
  std::uint32_t plant_fault_flags = 0;
};

struct SessionStep {
  CycleInput in;              // what the core saw (the setpoint included), also when it did not run
  CycleOutput out;            // zero force unless driven
  bool drive = false;         // the axis is driven (the plant watchdog watches it for silence)
  bool enable = false;        // this sample's command goes with enable = true: driven and the input valid
  bool in_control = false;    // the plant applied this controller's commands
  bool origin_changed = false;  // the driving started on a new plant: the reference origin moved (publish it)
  std::uint32_t trip = 0;     // the reason this sample stopped the axis, 0: none
  EnvelopeCheck envelope;     // this sample's check
  AxisRow row;                // the axis's status row of this sample (common/status_row.hpp)
};

class AxisSession {
 public:
  // Setup: builds the core (allocates its profile copy); throws std::invalid_argument on a bad configuration.
  AxisSession(unsigned axis, const AxisConfig& core, const ProfileSet& model, const SupervisorConfig& supervision,
              const EnvelopeLimits& limits, const Trajectory& reference, const SessionConfig& config);

  // Setup: the id of this controller's command writer (the plant names it in command_source).
  void set_own_id(std::uint64_t id) noexcept { own_id_ = id; }

  // RT-safe: no allocation, no locks, no syscalls, no exceptions.
  SessionStep step(const SessionSample& s) noexcept;
  // RT-safe. The plant watchdog found the driven axis silent: the next sample sees the loss.
  void on_loss() noexcept { supervisor_.on_loss(); }
  // RT-safe. An operator's disable / enable (refused while the last sample was outside the envelope).
  void disable() noexcept { supervisor_.disable(); }
  EnableResult enable() noexcept { return supervisor_.enable(last_check_.inside()); }
  // RT-safe. A new scheme or gains from the next sample on; returns the configuration's new revision.
  std::uint64_t retune(const Tuning& tuning) noexcept {
    core_.retune(tuning);
    return ++config_revision_;
  }

  AxisController& core() noexcept { return core_; }
  const AxisController& core() const noexcept { return core_; }
  const PlantSupervisor& supervisor() const noexcept { return supervisor_; }
  const EnvelopeCheck& last_check() const noexcept { return last_check_; }
  std::int64_t origin_ns() const noexcept { return origin_ns_; }
  bool have_profile() const noexcept { return have_profile_; }
  // The last force sent with enable = true.
  double last_driven_force_n() const noexcept { return last_driven_force_n_; }

 private:
  void fill_row(SessionStep& r, const SessionSample& s) const noexcept;

  const unsigned axis_;
  AxisController core_;
  PlantSupervisor supervisor_;
  MotionEnvelope envelope_;
  const Trajectory reference_;
  const SessionConfig config_;
  const bool auto_start_;  // the supervisor's: the first plant is driven without an enable
  const bool have_profile_;
  std::uint64_t own_id_ = 0;
  EnvelopeCheck last_check_;           // the last sample's: an enable needs it inside
  std::uint32_t foreign_run_ = 0;      // consecutive driven samples with another writer's command applied
  std::int64_t origin_ns_ = 0;         // plant time at which the reference's time is zero
  double t_ref_s_ = 0.0;               // reference time of the last driven sample: it resumes from here
  bool driven_before_ = false;
  double last_driven_force_n_ = 0.0;
  std::uint64_t driven_source_ = 0;    // the writer of the plant driven last
  std::uint64_t config_revision_ = 0;  // +1 per retune()
};

}  // namespace tribo::control
