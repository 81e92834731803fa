#pragma once
// A CiA 402 servo drive in cyclic synchronous torque mode whose motor is tribo's table model, for testing the
// bridge against something that behaves like a drive (tribo-virtual-drive). It is a CANopen slave: NMT, an SDO
// server for the objects below, synchronous PDOs (the target torque received in RPDO1 takes effect at the next
// SYNC; each SYNC samples the table and answers with TPDO1 and TPDO2), and its own communication watchdog:
// operation enabled and no SYNC, or no RPDO1, for watchdog_periods periods triggers the abort connection
// option (0x6007: 1 fault, 2 disable voltage, 3 quick stop), with an EMCY. Frames it does not expect are
// ignored and counted. Pure: time comes in with every call.
#include <array>
#include <cstdint>

#include "tribo/common/profile.hpp"
#include "tribo/common/vocabulary.hpp"
#include "tribo/drive/canopen.hpp"
#include "tribo/drive/cia402.hpp"
#include "tribo/drive/pdo.hpp"
#include "tribo/drive/scaling.hpp"
#include "tribo/plant/table_model.hpp"

namespace tribo::drive {

struct VirtualDriveConfig {
  std::uint8_t node = 1;
  DriveScaling scaling;
  plant::TableParams table;
  double period_s = 0.001;      // expected SYNC period (0x1006 may change it)
  int watchdog_periods = kWatchdogPeriods;  // SYNC or RPDO1 missing this long: abort connection
  double max_speed_mps = 1e300; // overspeed: a faster table at a SYNC faults the drive (torque off at once)
};

// Up to four frames a call may answer with.
struct Outbox {
  std::array<CanFrame, 4> frames{};
  int count = 0;
  void push(const CanFrame& f) noexcept {
    if (count < static_cast<int>(frames.size())) frames[static_cast<std::size_t>(count++)] = f;
  }
};

class VirtualDrive {
 public:
  // Setup. Throws std::invalid_argument on a bad table or profile.
  VirtualDrive(const VirtualDriveConfig& config, const ProfileSet& truth, double x0_m, std::int64_t t0_ns);

  // RT-safe. A frame received at t_ns.
  void on_frame(const CanFrame& frame, std::int64_t t_ns, Outbox& out) noexcept;
  // RT-safe. Time t_ns has come without a frame: the SYNC watchdog.
  void on_idle(std::int64_t t_ns, Outbox& out) noexcept;

  State state() const noexcept { return machine_.state(); }
  bool operational() const noexcept { return nmt_ == Nmt::operational; }
  std::uint64_t unexpected_frames() const noexcept { return unexpected_; }
  std::uint64_t watchdog_trips() const noexcept { return trips_; }
  std::uint64_t overspeed_trips() const noexcept { return overspeed_trips_; }
  // How long the SYNC had been silent at the last trip, ns (0: the RPDOs stopped while the SYNC went on).
  std::int64_t last_trip_silence_ns() const noexcept { return trip_silence_ns_; }
  std::uint64_t syncs() const noexcept { return syncs_; }
  const plant::TableModel& table() const noexcept { return table_; }
  double torque_force_n() const noexcept { return force_n_; }

 private:
  enum class Nmt { pre_operational, operational, stopped };
  void on_sdo(const SdoRequest& r, Outbox& out) noexcept;
  void on_sync(std::int64_t t_ns, Outbox& out) noexcept;
  void advance_to(std::int64_t t_ns) noexcept;
  void abort_connection(Outbox& out) noexcept;
  void settle_machine() noexcept;  // automatic transitions: fault reaction done, quick stop done

  VirtualDriveConfig config_;
  plant::TableModel table_;
  DriveStateMachine machine_;
  Nmt nmt_ = Nmt::pre_operational;
  std::int64_t t_ns_;
  std::int64_t last_sync_ns_;
  bool synced_ = false;
  std::uint64_t syncs_ = 0;
  std::uint64_t rpdo_at_sync_ = 0;   // syncs_ when the last RPDO1 arrived
  double force_n_ = 0.0;             // force in effect now
  double impulse_n_s_ = 0.0;         // since the last SYNC
  std::int16_t target_permille_ = 0; // received, takes effect at the next SYNC
  std::int8_t mode_ = 0;             // 0x6060 / 0x6061
  std::int16_t abort_option_ = 3;    // 0x6007
  std::int16_t quick_stop_option_ = 2;  // 0x605A
  std::uint16_t max_torque_permille_ = 32767;  // 0x6072
  std::uint32_t cycle_period_us_;    // 0x1006
  PdoMap rpdo1_;                     // 0x1600; as written by the master (empty until then)
  std::array<PdoMap, 3> tpdo_;       // 0x1A00..0x1A02
  std::uint64_t unexpected_ = 0;
  std::uint64_t trips_ = 0;
  std::uint64_t overspeed_trips_ = 0;
  std::int64_t trip_silence_ns_ = 0;
};

}  // namespace tribo::drive
