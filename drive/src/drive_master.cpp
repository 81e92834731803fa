#include "tribo/drive/drive_master.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <stdexcept>

namespace tribo::drive {
namespace {
constexpr int kReadsPastTheWait = 64;  // frames read without waiting once a period's wait is over
std::string hex(std::uint32_t v, int digits) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%0*X", digits, v);
  return buf;
}
}  // namespace

// Setup: one expedited SDO, waiting for its answer. Returns the uploaded value.
std::uint32_t DriveMaster::sdo(bool download, std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                               std::uint8_t size, const char* what) {
  const std::string object = hex(index, 4) + ":" + std::to_string(sub) + " (" + what + ")";
  const CanFrame request = download ? sdo_download(config_.node, index, sub, value, size)
                                    : sdo_upload(config_.node, index, sub);
  if (!transport_.send(request)) throw std::runtime_error("drive: cannot send the SDO for " + object);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(config_.sdo_timeout_ms);
  CanFrame f;
  while (std::chrono::steady_clock::now() < deadline) {
    if (!transport_.receive(f, 10000)) continue;
    const auto reply = parse_sdo_reply(f, config_.node);
    if (!reply || reply->index != index || reply->sub != sub) {
      ++unexpected_;
      continue;
    }
    if (reply->kind == SdoReply::Kind::abort) {
      throw std::runtime_error("drive node " + std::to_string(config_.node) + " refused " + object + ": abort code " +
                               hex(reply->value, 8));
    }
    if (download != (reply->kind == SdoReply::Kind::download_done)) {
      throw std::runtime_error("drive: unexpected SDO answer for " + object);
    }
    return reply->value;
  }
  throw std::runtime_error("drive node " + std::to_string(config_.node) + " did not answer the SDO for " + object +
                           " within " + std::to_string(config_.sdo_timeout_ms) +
                           " ms: is it powered, on this transport, with this node id (drive.node_id)?");
}

void DriveMaster::configure() {
  if (!config_.rpdo1.contains(od::kControlword) || !config_.rpdo1.contains(od::kTargetTorque)) {
    throw std::runtime_error("drive.rpdo1 (" + to_string(config_.rpdo1) + ") must map 6040 (controlword) and 6071 "
                             "(target torque)");
  }
  for (std::uint16_t index : {od::kStatusword, od::kPositionActual, od::kVelocityActual, od::kTorqueActual}) {
    if (!config_.tpdo1.contains(index) && !config_.tpdo2.contains(index)) {
      throw std::runtime_error("drive.tpdo1 / drive.tpdo2 (" + to_string(config_.tpdo1) + " / " +
                               to_string(config_.tpdo2) + ") must map " + hex(index, 4).substr(2) +
                               " (statusword 6041, position 6064, velocity 606C, torque actual 6077 are all needed)");
    }
  }
  transport_.send(nmt(NmtCommand::pre_operational, config_.node));
  sdo(true, od::kControlword, 0, cw::kDisableVoltage, 2, "controlword: disable voltage");
  sdo(true, od::kModesOfOperation, 0, static_cast<std::uint8_t>(kModeCyclicSynchronousTorque), 1,
      "modes of operation: cyclic synchronous torque");
  const auto mode = static_cast<std::int8_t>(sdo(false, od::kModesDisplay, 0, 0, 0, "modes of operation display"));
  if (mode != kModeCyclicSynchronousTorque) {
    throw std::runtime_error("drive: modes of operation display 0x6061 shows " + std::to_string(mode) +
                             ", not 10 (cyclic synchronous torque)");
  }
  sdo(true, od::kAbortConnectionOption, 0, static_cast<std::uint16_t>(config_.abort_connection_option), 2,
      "abort connection option");
  sdo(true, od::kQuickStopOption, 0, static_cast<std::uint16_t>(config_.quick_stop_option), 2, "quick stop option");
  sdo(true, od::kCommCyclePeriod, 0, static_cast<std::uint32_t>(config_.period_s * 1e6 + 0.5), 4,
      "communication cycle period");
  sdo(true, od::kMaxTorque, 0, static_cast<std::uint16_t>(config_.max_torque_permille), 2, "max torque");
  auto map = [&](std::uint16_t index, const PdoMap& m, const char* what) {
    sdo(true, index, 0, 0, 1, what);
    for (std::uint8_t i = 0; i < m.count; ++i) sdo(true, index, static_cast<std::uint8_t>(i + 1), m.entries[i].encoded(), 4, what);
    sdo(true, index, 0, m.count, 1, what);
  };
  map(od::kRpdo1Mapping, config_.rpdo1, "RPDO1 mapping");
  map(od::kTpdo1Mapping, config_.tpdo1, "TPDO1 mapping");
  map(od::kTpdo2Mapping, config_.tpdo2, "TPDO2 mapping");
  if (config_.simulated_friction) map(od::kTpdo3Mapping, simulated_friction_tpdo3(), "TPDO3 mapping (simulated friction)");
  const auto sw = static_cast<std::uint16_t>(sdo(false, od::kStatusword, 0, 0, 0, "statusword"));
  const auto s = decode_state(sw);
  state_known_ = s.has_value();
  if (s) state_ = *s;
  transport_.send(nmt(NmtCommand::start, config_.node));
}

// RT-safe.
void DriveMaster::note_late(const CanFrame& f) noexcept {
  if (f.id == cob_emcy(config_.node) && f.dlc == 8) {
    ++emergencies_;
    last_emcy_ = static_cast<std::uint16_t>(f.data[0] | (f.data[1] << 8));
  } else {
    ++late_;
  }
}

// RT-safe.
void DriveMaster::send_outputs(double force_n, bool enable) noexcept {
  controlword_ = enable && state_known_ ? controlword_towards_enabled(state_, controlword_) : cw::kDisableVoltage;
  const bool torque = enable && state_known_ && state_ == State::operation_enabled;
  ProcessData out;
  out.controlword = controlword_;
  out.target_torque = torque ? scaling_.permille(force_n) : std::int16_t{0};
  transport_.send(pack(config_.rpdo1, out, cob_rpdo1(config_.node)));
  in_ = ProcessData{};
  have1_ = config_.tpdo1.count == 0;
  have2_ = config_.tpdo2.count == 0;
  have3_ = !config_.simulated_friction;
}

// RT-safe.
bool DriveMaster::accept(const CanFrame& f) noexcept {
  if (f.id == cob_tpdo1(config_.node) && unpack(config_.tpdo1, f, in_)) {
    have1_ = true;
  } else if (f.id == cob_tpdo2(config_.node) && unpack(config_.tpdo2, f, in_)) {
    have2_ = true;
  } else if (config_.simulated_friction && f.id == cob_tpdo3(config_.node) &&
             unpack(simulated_friction_tpdo3(), f, in_)) {
    have3_ = true;
  } else if (f.id == cob_emcy(config_.node) && f.dlc == 8) {
    ++emergencies_;
    last_emcy_ = static_cast<std::uint16_t>(f.data[0] | (f.data[1] << 8));
  } else {
    return false;
  }
  return true;
}

// RT-safe.
DriveSample DriveMaster::finish() noexcept {
  DriveSample s;
  s.statusword = in_.statusword;
  s.position_m = scaling_.meters(in_.position);
  s.velocity_mps = static_cast<double>(in_.velocity) / scaling_.counts_per_m();
  s.applied_force_n = scaling_.newtons(in_.torque_actual);
  if (config_.simulated_friction) s.true_friction_n = static_cast<double>(in_.simulated_friction) * 1e-3;
  s.fresh = inputs_complete();
  if (s.fresh) {
    const auto st = decode_state(s.statusword);
    state_known_ = st.has_value();
    if (st) state_ = *st;
  }
  s.state_known = state_known_;
  s.state = state_;
  return s;
}

// RT-safe.
DriveSample DriveMaster::cycle(double force_n, bool enable, int wait_us) noexcept {
  DriveMaster* self = this;
  DriveBus bus(transport_, &self, 1);
  DriveSample s;
  bus.cycle(&force_n, &enable, wait_us, &s);
  unexpected_ += bus.unexpected_frames();
  return s;
}

// RT-safe.
DriveMaster* DriveBus::find(const CanFrame& f) const noexcept {
  const auto node = static_cast<std::uint8_t>(f.id & 0x7F);
  for (std::size_t i = 0; i < count_; ++i) {
    if (masters_[i]->node() == node) return masters_[i];
  }
  return nullptr;
}

// RT-safe.
void DriveBus::cycle(const double* forces, const bool* enables, int wait_us, DriveSample* out) noexcept {
  // Whatever is still queued answered an earlier SYNC (it came after that period stopped waiting): taking it for
  // this period's would shift every later sample by a period, so it is dropped and counted by its drive.
  CanFrame f;
  while (transport_.receive(f, 0)) {
    if (DriveMaster* m = find(f)) {
      m->note_late(f);
    } else {
      ++unexpected_;
    }
  }
  for (std::size_t i = 0; i < count_; ++i) masters_[i]->send_outputs(forces[i], enables[i]);
  transport_.send(sync());
  const auto t0 = std::chrono::steady_clock::now();
  auto complete = [&] {
    for (std::size_t i = 0; i < count_; ++i) {
      if (!masters_[i]->inputs_complete()) return false;
    }
    return true;
  };
  // Past the wait, what is already queued still counts (non-blocking reads, at most kReadsPastTheWait: a flood of
  // frames cannot hold the cycle): it answered this SYNC. Only what has not come by then is left for the next
  // period to drop as late. (Breaking off at once instead made a period whose thread was pre-empted for a
  // microsecond drop answers that were already there.)
  int past_the_wait = 0;
  while (!complete()) {
    const auto waited =
        std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now() - t0).count();
    const int remaining_us = std::max(0, wait_us - static_cast<int>(waited));
    if (remaining_us == 0 && ++past_the_wait > kReadsPastTheWait) break;
    if (!transport_.receive(f, remaining_us)) break;
    DriveMaster* m = find(f);
    if (m == nullptr || !m->accept(f)) ++unexpected_;
  }
  for (std::size_t i = 0; i < count_; ++i) out[i] = masters_[i]->finish();
}

}  // namespace tribo::drive
