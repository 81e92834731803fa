#pragma once
// The bridge's side of one CiA 402 drive over a FrameTransport: set-up by SDO (mode of operation 10, confirmed in
// 0x6061; abort connection and quick stop options, so that the drive stops on its own if the bridge dies; cycle
// period; maximum torque; tribo's PDO mapping), NMT start, then one exchange per period: RPDO1 (controlword,
// target torque, or whatever MasterConfig maps) and SYNC out, TPDO1 and TPDO2 back. The controlword walks the state machine towards operation
// enabled while `enable` holds, checking the statusword after every step, and sends disable voltage otherwise.
#include <cstdint>
#include <limits>
#include <string>

#include "tribo/drive/cia402.hpp"
#include "tribo/drive/pdo.hpp"
#include "tribo/drive/scaling.hpp"
#include "tribo/drive/transport.hpp"

namespace tribo::drive {

struct MasterConfig {
  std::uint8_t node = 1;
  double period_s = 0.001;
  int abort_connection_option = 3;  // 0x6007 on the drive: quick stop when the bridge goes silent
  int quick_stop_option = 2;        // 0x605A: quick stop ramp, then switch on disabled
  int max_torque_permille = 32767;  // 0x6072
  int sdo_timeout_ms = 200;
  bool simulated_friction = false;  // also map TPDO3 (tribo-virtual-drive's true friction, 0x2001)
  PdoMap rpdo1 = default_rpdo1();   // must carry 0x6040 and 0x6071
  PdoMap tpdo1 = default_tpdo1();   // TPDO1 and TPDO2 together must carry 0x6041, 0x6064, 0x606C, 0x6077
  PdoMap tpdo2 = default_tpdo2();
};

struct DriveSample {
  bool fresh = false;          // both TPDOs of this period arrived
  bool state_known = false;    // the statusword decodes to a CiA 402 state
  State state = State::not_ready_to_switch_on;
  std::uint16_t statusword = 0;
  double position_m = 0.0;
  double velocity_mps = 0.0;
  double applied_force_n = 0.0;  // torque actual over the last period, as force on the table
  double true_friction_n = std::numeric_limits<double>::quiet_NaN();  // simulated_friction only
};

class DriveMaster {
 public:
  DriveMaster(FrameTransport& transport, const MasterConfig& config, const DriveScaling& scaling) noexcept
      : transport_(transport), config_(config), scaling_(scaling) {}

  // Setup, blocking. Throws std::runtime_error naming the object, and the drive's abort code, when a step fails.
  void configure();
  // RT-safe. One period of this drive alone on its transport: RPDO1 with the controlword for `enable` and the
  // torque for force_n (zero unless the drive is in operation enabled), then SYNC; waits up to wait_us for the
  // TPDOs. Several drives on one transport: DriveBus.
  DriveSample cycle(double force_n, bool enable, int wait_us) noexcept;

  // The steps of a period, for a bus of several drives (DriveBus). RT-safe.
  void send_outputs(double force_n, bool enable) noexcept;  // RPDO1, no SYNC; starts the period's inputs
  bool accept(const CanFrame& f) noexcept;  // a frame of this node's (TPDO, EMCY): taken; else false
  void note_late(const CanFrame& f) noexcept;  // a frame of this node's left from an earlier period: counted
  bool inputs_complete() const noexcept { return have1_ && have2_ && have3_; }
  DriveSample finish() noexcept;  // the period's sample, from the inputs taken
  std::uint8_t node() const noexcept { return config_.node; }

  std::uint64_t unexpected_frames() const noexcept { return unexpected_; }
  // Frames that arrived after their period's wait and were dropped at the next period.
  std::uint64_t late_frames() const noexcept { return late_; }
  std::uint64_t emergencies() const noexcept { return emergencies_; }
  std::uint16_t last_emergency_code() const noexcept { return last_emcy_; }

 private:
  std::uint32_t sdo(bool download, std::uint16_t index, std::uint8_t sub, std::uint32_t value, std::uint8_t size,
                    const char* what);

  FrameTransport& transport_;
  MasterConfig config_;
  DriveScaling scaling_;
  std::uint16_t controlword_ = cw::kDisableVoltage;
  State state_ = State::not_ready_to_switch_on;
  bool state_known_ = false;
  std::uint64_t unexpected_ = 0;
  std::uint64_t late_ = 0;
  std::uint64_t emergencies_ = 0;
  std::uint16_t last_emcy_ = 0;
  ProcessData in_;  // this period's inputs so far
  bool have1_ = false, have2_ = false, have3_ = false;
};

// Several drives on one transport (one CAN bus, or one gateway), one SYNC for all: each period every drive's
// RPDO1, then SYNC, then every drive's TPDOs, routed by node id. The masters are the caller's (configured each).
class DriveBus {
 public:
  DriveBus(FrameTransport& transport, DriveMaster* const* masters, std::size_t count) noexcept
      : transport_(transport), masters_(masters), count_(count) {}
  // RT-safe. forces, enables: one per drive; out: one sample per drive. Waits up to wait_us for every TPDO.
  void cycle(const double* forces, const bool* enables, int wait_us, DriveSample* out) noexcept;
  std::uint64_t unexpected_frames() const noexcept { return unexpected_; }  // of no drive of this bus

 private:
  DriveMaster* find(const CanFrame& f) const noexcept;
  FrameTransport& transport_;
  DriveMaster* const* masters_;
  std::size_t count_;
  std::uint64_t unexpected_ = 0;
};

}  // namespace tribo::drive
