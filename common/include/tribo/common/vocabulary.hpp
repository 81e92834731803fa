#pragma once
// The words every layer shares: the compensation schemes and the controller's fault bits. They sit below the
// control core, the DDS adapters and the monitor, so that none of those has to include another to name them
// (the IDL mirrors both: idl/tribo.idl's Scheme and CONTROLLER_FAULT_*).
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace tribo {

// Which friction model the observer and the compensation use (the paper's eq. (5) with f_s(x), a constant, none).
enum class Scheme { none, constant, position, asymmetric };
// Its names (a choice parameter, common/param_registry.hpp).
constexpr std::array<const char*, 4> choice_names(Scheme) { return {"none", "constant", "position", "asymmetric"}; }

std::optional<Scheme> scheme_from_name(std::string_view name) noexcept;
const char* scheme_name(Scheme scheme) noexcept;

// run.network: where a process's DDS traffic goes. subnet: every interface, with multicast discovery (several
// hosts, the two-host set-up; the default); host: the loopback interface only (discovery and data stay on this
// host, as ROS 2's localhost-only range). DDS-Security applies on top of either.
enum class Network { host, subnet };
constexpr std::array<const char*, 2> choice_names(Network) { return {"host", "subnet"}; }

// AxisStatus.faults (CONTROLLER_FAULT_* in the IDL).
inline constexpr std::uint32_t kFaultPlantLost = 1;
inline constexpr std::uint32_t kFaultPlantChanged = 2;
inline constexpr std::uint32_t kFaultPlantGap = 4;
inline constexpr std::uint32_t kFaultOperator = 8;
// The motion envelope (control/envelope.hpp) and the controller's own checks: each latches the axis.
inline constexpr std::uint32_t kFaultFollowingError = 16;  // |x - x_d| beyond the following-error limit
inline constexpr std::uint32_t kFaultTravel = 32;          // x beyond a soft travel limit
inline constexpr std::uint32_t kFaultSpeed = 64;           // |v| beyond the maximum speed
inline constexpr std::uint32_t kFaultObserver = 128;       // the observer's state was not finite (it was reset)
inline constexpr std::uint32_t kFaultForeignWriter = 256;  // the plant applied another writer's commands while
                                                           // this controller drove it
inline constexpr std::uint32_t kEnvelopeFaults = kFaultFollowingError | kFaultTravel | kFaultSpeed;

// What a command's writer is to a plant (dds/announced.hpp decides, plant/command_guard.hpp acts): a controller
// that announced itself for the plant's machine, a writer discovery has not described yet (its commands are not
// applied until it has), or a stranger (refused, and the plant latches zero force).
enum class WriterTrust : std::uint8_t { controller, unknown, stranger };

// The loop's watchdog, one definition: a party silent for this many periods is lost and the safe action is taken
// (the plant's command guard: no fresh command; the controller's plant watchdog and supervisor: no plant state;
// the virtual drive's default for a missing SYNC or RPDO, drive.watchdog_periods).
inline constexpr int kWatchdogPeriods = 3;

// Not RT (allocates): the fault bits in words, for logs and the operator's tools ("no fault" for none).
std::string fault_names(std::uint32_t faults);

}  // namespace tribo
