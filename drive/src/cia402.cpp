#include "tribo/drive/cia402.hpp"

namespace tribo::drive {

const char* state_name(State s) noexcept {
  switch (s) {
    case State::not_ready_to_switch_on: return "not ready to switch on";
    case State::switch_on_disabled: return "switch on disabled";
    case State::ready_to_switch_on: return "ready to switch on";
    case State::switched_on: return "switched on";
    case State::operation_enabled: return "operation enabled";
    case State::quick_stop_active: return "quick stop active";
    case State::fault_reaction_active: return "fault reaction active";
    case State::fault: return "fault";
  }
  return "unknown";
}

// RT-safe.
std::optional<State> decode_state(std::uint16_t sw) noexcept {
  switch (sw & 0x004F) {
    case 0x0000: return State::not_ready_to_switch_on;
    case 0x0040: return State::switch_on_disabled;
    case 0x000F: return State::fault_reaction_active;
    case 0x0008: return State::fault;
    default: break;
  }
  switch (sw & 0x006F) {
    case 0x0021: return State::ready_to_switch_on;
    case 0x0023: return State::switched_on;
    case 0x0027: return State::operation_enabled;
    case 0x0007: return State::quick_stop_active;
    default: break;
  }
  return std::nullopt;
}

// RT-safe.
std::uint16_t statusword_of(State s) noexcept {
  constexpr std::uint16_t kVoltage = 0x0010, kRemote = 0x0200;
  switch (s) {
    case State::not_ready_to_switch_on: return kRemote;
    case State::switch_on_disabled: return kRemote | 0x0040;
    case State::ready_to_switch_on: return kRemote | kVoltage | 0x0021;
    case State::switched_on: return kRemote | kVoltage | 0x0023;
    case State::operation_enabled: return kRemote | kVoltage | 0x0027;
    case State::quick_stop_active: return kRemote | kVoltage | 0x0007;
    case State::fault_reaction_active: return kRemote | 0x000F;
    case State::fault: return kRemote | 0x0008;
  }
  return kRemote;
}

namespace {
// The commands, by the controlword bits that define them (fault reset is separate: an edge of bit 7).
bool is_shutdown(std::uint16_t c) { return (c & 0x0087) == 0x0006; }
bool is_switch_on(std::uint16_t c) { return (c & 0x008F) == 0x0007; }
bool is_enable_operation(std::uint16_t c) { return (c & 0x008F) == 0x000F; }
bool is_disable_voltage(std::uint16_t c) { return (c & 0x0082) == 0x0000; }
bool is_quick_stop(std::uint16_t c) { return (c & 0x0086) == 0x0002; }
}  // namespace

// RT-safe.
void DriveStateMachine::boot() noexcept {
  if (state_ == State::not_ready_to_switch_on) state_ = State::switch_on_disabled;
}

// RT-safe.
int DriveStateMachine::on_controlword(std::uint16_t c) noexcept {
  const bool reset_edge = (c & cw::kFaultReset) && !(last_controlword_ & cw::kFaultReset);
  last_controlword_ = c;
  switch (state_) {
    case State::switch_on_disabled:
      if (is_shutdown(c)) { state_ = State::ready_to_switch_on; return 2; }
      break;
    case State::ready_to_switch_on:
      if (is_switch_on(c)) { state_ = State::switched_on; return 3; }
      if (is_enable_operation(c)) { state_ = State::operation_enabled; return 4; }  // 3 + 4
      if (is_disable_voltage(c) || is_quick_stop(c)) { state_ = State::switch_on_disabled; return 7; }
      break;
    case State::switched_on:
      if (is_enable_operation(c)) { state_ = State::operation_enabled; return 4; }
      if (is_shutdown(c)) { state_ = State::ready_to_switch_on; return 6; }
      if (is_disable_voltage(c) || is_quick_stop(c)) { state_ = State::switch_on_disabled; return 10; }
      break;
    case State::operation_enabled:
      if (is_switch_on(c)) { state_ = State::switched_on; return 5; }
      if (is_shutdown(c)) { state_ = State::ready_to_switch_on; return 8; }
      if (is_disable_voltage(c)) { state_ = State::switch_on_disabled; return 9; }
      if (is_quick_stop(c)) { state_ = State::quick_stop_active; return 11; }
      break;
    case State::quick_stop_active:
      if (is_disable_voltage(c)) { state_ = State::switch_on_disabled; return 12; }
      if (is_enable_operation(c) && quick_stop_option_ >= 5) { state_ = State::operation_enabled; return 16; }
      break;
    case State::fault:
      if (reset_edge) { state_ = State::switch_on_disabled; return 15; }
      break;
    case State::not_ready_to_switch_on:
    case State::fault_reaction_active: break;
  }
  return 0;
}

// RT-safe.
void DriveStateMachine::fault() noexcept {
  if (state_ != State::fault) state_ = State::fault_reaction_active;
}

// RT-safe.
void DriveStateMachine::fault_reaction_done() noexcept {
  if (state_ == State::fault_reaction_active) state_ = State::fault;
}

// RT-safe.
void DriveStateMachine::quick_stop_done() noexcept {
  if (state_ == State::quick_stop_active && quick_stop_option_ <= 4) state_ = State::switch_on_disabled;
}

// RT-safe.
std::uint16_t controlword_towards_enabled(State s, std::uint16_t previous) noexcept {
  switch (s) {
    case State::fault: return (previous & cw::kFaultReset) ? cw::kDisableVoltage : cw::kFaultReset;
    case State::switch_on_disabled: return cw::kShutdown;
    case State::ready_to_switch_on: return cw::kSwitchOn;
    case State::switched_on:
    case State::operation_enabled: return cw::kEnableOperation;
    case State::quick_stop_active: return cw::kDisableVoltage;  // back through switch on disabled
    case State::not_ready_to_switch_on:
    case State::fault_reaction_active: break;
  }
  return cw::kDisableVoltage;
}

}  // namespace tribo::drive
