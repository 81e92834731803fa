#pragma once
// One controller tick as the loop reports it: the tick (what is the same for every axis) and one row per axis.
// The fields are listed once, here, in the order of idl/tribo.idl's ControllerTick and AxisStatus; everything
// that carries them expands these lists: the DDS fill and read (dds/status.hpp), the record's CSV columns
// (monitor/record.hpp; the MCAP schema is the IDL itself), the controller's queues and the offline twin's rows.
// A unit test holds the lists to the IDL. A new field is its line here, its line in the IDL, and the code that
// sets it (control/axis_session.cpp for an axis, controller/node for a tick).
//
// X(type, field, column, unit, default): `field` is the member's name and the IDL's; `column` the record's CSV column;
// `unit` how the record writes it: same, or us (an integer of ns written as us; -1 stays -1, "not measured").
#include <array>
#include <cstdint>
#include <limits>
#include <type_traits>

#include "tribo/common/vocabulary.hpp"

namespace tribo {

// What the controller is doing with an axis's plant (msg::ControllerState).
enum class ControllerState { waiting, active, latched, standby };
constexpr std::array<const char*, 4> choice_names(ControllerState) {
  return {"waiting", "active", "latched", "standby"};
}

// A measurement the loop did not take (offline: no wall clock, no second process).
inline constexpr std::int64_t kNotMeasuredNs = -1;
inline constexpr double kNotMeasured = -1.0;
inline constexpr double kNotKnown = std::numeric_limits<double>::quiet_NaN();

// The tick's fields (msg::ControllerTick without axis_count, which frames a batch).
#define TRIBO_TICK_FIELDS(X)                                                                               \
  X(std::uint64_t, seq, status_seq, same, 0)  /* +1 every tick a controller reports: a gap is a lost tick */ \
  X(std::uint64_t, state_seq, state_seq, same, 0)  /* the MachineState answered */                           \
  X(std::int64_t, state_sample_time_ns, state_sample_time_ns, same, 0)  /* its sample time, plant clock */     \
  X(std::int64_t, cycle_start_ns, cycle_start_ns, same, kNotMeasuredNs)                                      \
  X(std::int64_t, sample_age_ns, sample_age_us, us, kNotMeasuredNs)                                          \
  X(std::int64_t, compute_ns, compute_us, us, kNotMeasuredNs)                                                \
  X(std::int64_t, wake_latency_ns, wake_latency_us, us, kNotMeasuredNs)                                      \
  X(std::int64_t, plant_wake_latency_ns, plant_wake_latency_us, us, kNotMeasuredNs)                          \
  X(std::uint64_t, states_skipped, states_skipped, same, 0)                                                  \
  X(std::uint64_t, states_refused, states_refused, same, 0)                                                  \
  X(std::uint64_t, status_dropped, status_dropped, same, 0)                                                  \
  X(std::uint64_t, cycle_allocations, cycle_allocations, same, 0)                                            \
  X(std::uint64_t, deadline_misses, deadline_misses, same, 0)                                                \
  X(double, cpu_time_ms, cpu_time_ms, same, kNotMeasured)                                                    \
  X(double, rss_kib, rss_kib, same, kNotMeasured)                                                            \
  X(double, minor_faults, minor_faults, same, kNotMeasured)                                                  \
  X(double, plant_cpu_time_ms, plant_cpu_time_ms, same, kNotMeasured)                                        \
  X(double, plant_rss_kib, plant_rss_kib, same, kNotMeasured)                                                \
  X(double, plant_minor_faults, plant_minor_faults, same, kNotMeasured)                                      \
  X(std::uint64_t, controller_id, controller_id, same, 0)  /* who reported it: seq counts per controller */

// One axis's fields (msg::AxisStatus).
#define TRIBO_AXIS_FIELDS(X)                                                                               \
  X(std::uint32_t, axis, axis, same, 0)                                                                      \
  X(Scheme, scheme, scheme, same, Scheme::position)                                                          \
  X(double, setpoint_m, setpoint_m, same, 0.0)                                                               \
  X(double, position_m, position_m, same, 0.0)                                                               \
  X(double, velocity_mps, velocity_mps, same, 0.0)                                                           \
  X(double, error_m, error_m, same, 0.0)  /* position - setpoint */                                          \
  X(double, pd_force_n, pd_force_n, same, 0.0)                                                               \
  X(double, friction_estimate_n, friction_estimate_n, same, 0.0)                                             \
  X(double, compensation_n, compensation_n, same, 0.0)  /* what the command adds to the PD force */          \
  X(double, command_n, command_n, same, 0.0)                                                                 \
  X(double, c_hat, c_hat, same, 0.0)                                                                         \
  X(double, applied_force_n, applied_force_n, same, 0.0)                                                     \
  X(double, true_friction_n, true_friction_n, same, kNotKnown)  /* NaN: the plant does not know it */        \
  X(double, true_position_m, true_position_m, same, kNotKnown)  /* the table's own (a ballbar's), or NaN */  \
  X(bool, saturated, saturated, same, false)                                                                 \
  X(bool, input_valid, input_valid, same, true)                                                              \
  X(std::int64_t, plant_command_latency_ns, plant_command_latency_us, us, kNotMeasuredNs)                    \
  X(std::uint64_t, plant_commands_missed, plant_commands_missed, same, 0)                                    \
  X(std::uint32_t, plant_fault_flags, plant_fault_flags, same, 0)                                            \
  X(ControllerState, state, controller_state, same, ControllerState::waiting)                                \
  X(std::uint32_t, faults, controller_faults, same, 0)  /* kFault* bits, kept until the next enable */       \
  X(std::uint32_t, consistent_samples, consistent_samples, same, 0)                                          \
  X(bool, in_control, in_control, same, false)  /* the plant applied this controller's commands */           \
  X(std::uint64_t, config_revision, config_revision, same, 0)                                                \
  X(bool, blending, blending, same, false)  /* the command was slewing (bumpless transfer) */

#define TRIBO_ROW_MEMBER(type, field, column, unit, init) type field = init;
// Plain data, so that rows cross the cycle's lock-free queues.
struct TickRow {
  TRIBO_TICK_FIELDS(TRIBO_ROW_MEMBER)
};
struct AxisRow {
  TRIBO_AXIS_FIELDS(TRIBO_ROW_MEMBER)
};
#undef TRIBO_ROW_MEMBER
static_assert(std::is_trivially_copyable_v<TickRow> && std::is_trivially_copyable_v<AxisRow>);

}  // namespace tribo
