#pragma once
// CiA 402 (IEC 61800-7-201) drive profile: the power state machine driven by the controlword 0x6040 and read
// back from the statusword 0x6041, with the standard statusword masks; the objects tribo uses; and both sides of
// the state machine: the device's (tribo-virtual-drive) and the master's next step (tribo-drive-bridge).
// Pure and allocation-free.
#include <cstdint>
#include <optional>

namespace tribo::drive {

// Object dictionary indices (CiA 402, CiA 301).
namespace od {
inline constexpr std::uint16_t kCommCyclePeriod = 0x1006;       // UNSIGNED32, us
inline constexpr std::uint16_t kRpdo1Mapping = 0x1600;
inline constexpr std::uint16_t kTpdo1Mapping = 0x1A00;
inline constexpr std::uint16_t kTpdo2Mapping = 0x1A01;
inline constexpr std::uint16_t kTpdo3Mapping = 0x1A02;
inline constexpr std::uint16_t kSimulatedFriction = 0x2001;    // INTEGER32, mN: tribo-virtual-drive only
inline constexpr std::uint16_t kAbortConnectionOption = 0x6007;  // INTEGER16: 0 none, 1 fault, 2 disable voltage, 3 quick stop
inline constexpr std::uint16_t kControlword = 0x6040;           // UNSIGNED16
inline constexpr std::uint16_t kStatusword = 0x6041;            // UNSIGNED16
inline constexpr std::uint16_t kQuickStopOption = 0x605A;       // INTEGER16: 0..4 end in switch on disabled, 5..8 stay
inline constexpr std::uint16_t kModesOfOperation = 0x6060;      // INTEGER8
inline constexpr std::uint16_t kModesDisplay = 0x6061;          // INTEGER8
inline constexpr std::uint16_t kPositionActual = 0x6064;        // INTEGER32, counts
inline constexpr std::uint16_t kVelocityActual = 0x606C;        // INTEGER32, counts/s
inline constexpr std::uint16_t kTargetTorque = 0x6071;          // INTEGER16, per mille of rated torque
inline constexpr std::uint16_t kMaxTorque = 0x6072;             // UNSIGNED16, per mille of rated torque
inline constexpr std::uint16_t kTorqueActual = 0x6077;          // INTEGER16, per mille of rated torque
}  // namespace od

inline constexpr std::int8_t kModeCyclicSynchronousTorque = 10;

enum class State {
  not_ready_to_switch_on,
  switch_on_disabled,
  ready_to_switch_on,
  switched_on,
  operation_enabled,
  quick_stop_active,
  fault_reaction_active,
  fault
};
const char* state_name(State s) noexcept;

// RT-safe. The state a statusword shows, by the standard masks (0x004F for the first, second and last two
// states, 0x006F for the others); nullopt for a pattern the profile does not define.
std::optional<State> decode_state(std::uint16_t statusword) noexcept;
// RT-safe. The statusword a drive in state s reports (bit 4, voltage enabled, set from ready to switch on to
// quick stop active; bit 9, remote, always).
std::uint16_t statusword_of(State s) noexcept;

// Controlword commands (bits 7, 3, 2, 1, 0: fault reset, enable operation, quick stop (active low), enable
// voltage, switch on).
namespace cw {
inline constexpr std::uint16_t kShutdown = 0x0006;
inline constexpr std::uint16_t kSwitchOn = 0x0007;           // also "disable operation"
inline constexpr std::uint16_t kEnableOperation = 0x000F;    // also "switch on + enable operation"
inline constexpr std::uint16_t kDisableVoltage = 0x0000;
inline constexpr std::uint16_t kQuickStop = 0x0002;
inline constexpr std::uint16_t kFaultReset = 0x0080;         // acts on the rising edge of bit 7
}  // namespace cw

// The device side: CiA 402's power state machine. Transition numbers are the profile's.
class DriveStateMachine {
 public:
  // quick_stop_option (0x605A): 0..4 end a quick stop in switch on disabled (transition 12), 5..8 stay in
  // quick stop active, from which enable operation returns (transition 16).
  explicit DriveStateMachine(int quick_stop_option = 2) noexcept : quick_stop_option_(quick_stop_option) {}

  // RT-safe. Initialisation done: transition 0 + 1, not ready to switch on -> switch on disabled.
  void boot() noexcept;
  // RT-safe. A controlword from the master; returns the transition taken (0: none).
  int on_controlword(std::uint16_t controlword) noexcept;
  // RT-safe. A fault in any state: transition 13 (fault reaction active); fault_reaction_done() ends it (14).
  void fault() noexcept;
  void fault_reaction_done() noexcept;
  // RT-safe. The quick-stop ramp has stopped the motor: transition 12 with options 0..4.
  void quick_stop_done() noexcept;

  State state() const noexcept { return state_; }
  std::uint16_t statusword() const noexcept { return statusword_of(state_); }
  bool torque_enabled() const noexcept { return state_ == State::operation_enabled; }
  void set_quick_stop_option(int option) noexcept { quick_stop_option_ = option; }

 private:
  State state_ = State::not_ready_to_switch_on;
  std::uint16_t last_controlword_ = 0;
  int quick_stop_option_;
};

// RT-safe. The master side: the controlword that takes a drive in state s one step towards operation enabled
// (fault reset as a rising edge, so after a reset request it sends 0 first); in operation enabled, enable
// operation again.
std::uint16_t controlword_towards_enabled(State s, std::uint16_t previous_controlword) noexcept;

}  // namespace tribo::drive
