#include "tribo/drive/drive_master.hpp"

#include <chrono>
#include <cstdio>
#include <stdexcept>

namespace tribo::drive {
namespace {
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
  auto map = [&](std::uint16_t index, const auto& entries, const char* what) {
    sdo(true, index, 0, 0, 1, what);
    for (std::size_t i = 0; i < entries.size(); ++i) {
      sdo(true, index, static_cast<std::uint8_t>(i + 1), entries[i], 4, what);
    }
    sdo(true, index, 0, static_cast<std::uint32_t>(entries.size()), 1, what);
  };
  map(od::kRpdo1Mapping, kRpdo1Map, "RPDO1 mapping");
  map(od::kTpdo1Mapping, kTpdo1Map, "TPDO1 mapping");
  map(od::kTpdo2Mapping, kTpdo2Map, "TPDO2 mapping");
  if (config_.simulated_friction) map(od::kTpdo3Mapping, kTpdo3Map, "TPDO3 mapping (simulated friction)");
  const auto sw = static_cast<std::uint16_t>(sdo(false, od::kStatusword, 0, 0, 0, "statusword"));
  const auto s = decode_state(sw);
  state_known_ = s.has_value();
  if (s) state_ = *s;
  transport_.send(nmt(NmtCommand::start, config_.node));
}

// RT-safe.
DriveSample DriveMaster::cycle(double force_n, bool enable, int wait_us) noexcept {
  controlword_ = enable && state_known_ ? controlword_towards_enabled(state_, controlword_) : cw::kDisableVoltage;
  const bool torque = enable && state_known_ && state_ == State::operation_enabled;
  transport_.send(encode(Rpdo1{controlword_, torque ? scaling_.permille(force_n) : std::int16_t{0}}, config_.node));
  transport_.send(sync());

  DriveSample s;
  bool have1 = false, have2 = false, have3 = !config_.simulated_friction;
  const auto t0 = std::chrono::steady_clock::now();
  CanFrame f;
  while (!(have1 && have2 && have3)) {
    const auto waited =
        std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now() - t0).count();
    const int remaining_us = wait_us - static_cast<int>(waited);
    if (remaining_us < 0 || !transport_.receive(f, remaining_us)) break;
    if (const auto p1 = decode_tpdo1(f, config_.node)) {
      s.statusword = p1->statusword;
      s.position_m = scaling_.meters(p1->position_counts);
      have1 = true;
    } else if (const auto p2 = decode_tpdo2(f, config_.node)) {
      s.velocity_mps = static_cast<double>(p2->velocity_counts_per_s) / scaling_.counts_per_m();
      s.applied_force_n = scaling_.newtons(p2->torque_actual_permille);
      have2 = true;
    } else if (const auto p3 = decode_tpdo3(f, config_.node)) {
      s.true_friction_n = static_cast<double>(p3->true_friction_mn) * 1e-3;
      have3 = true;
    } else if (f.id == cob_emcy(config_.node) && f.dlc == 8) {
      ++emergencies_;
      last_emcy_ = static_cast<std::uint16_t>(f.data[0] | (f.data[1] << 8));
    } else {
      ++unexpected_;
    }
  }
  s.fresh = have1 && have2 && have3;
  if (have1) {
    const auto st = decode_state(s.statusword);
    state_known_ = st.has_value();
    if (st) state_ = *st;
  }
  s.state_known = state_known_;
  s.state = state_;
  return s;
}

}  // namespace tribo::drive
