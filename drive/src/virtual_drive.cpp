#include "tribo/drive/virtual_drive.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace tribo::drive {
namespace {
constexpr std::uint16_t kEmcyCommunication = 0x8130;  // CiA 301: life guard / heartbeat error

template <std::size_t N>
bool mapped(const std::array<std::uint32_t, N>& map, std::uint8_t count, const std::array<std::uint32_t, N>& want) {
  return count == N && map == want;
}
}  // namespace

VirtualDrive::VirtualDrive(const VirtualDriveConfig& config, const ProfileSet& truth, double x0_m, std::int64_t t0_ns)
    : config_(config),
      table_(config.table, truth, x0_m),
      t_ns_(t0_ns),
      last_sync_ns_(t0_ns),
      cycle_period_us_(static_cast<std::uint32_t>(std::lround(config.period_s * 1e6))) {
  machine_.boot();
}

// RT-safe.
void VirtualDrive::advance_to(std::int64_t t_ns) noexcept {
  if (t_ns <= t_ns_) return;
  const double dt = static_cast<double>(t_ns - t_ns_) * 1e-9;
  table_.advance(dt, force_n_);
  impulse_n_s_ += force_n_ * dt;
  t_ns_ = t_ns;
}

// RT-safe.
void VirtualDrive::settle_machine() noexcept {
  if (machine_.state() == State::fault_reaction_active) machine_.fault_reaction_done();  // torque is off at once
  if (machine_.state() == State::quick_stop_active && table_.velocity_mps() == 0.0) machine_.quick_stop_done();
  if (!machine_.torque_enabled()) force_n_ = 0.0;
}

// RT-safe.
void VirtualDrive::abort_connection(Outbox& out) noexcept {
  ++trips_;
  CanFrame emcy;
  emcy.id = cob_emcy(config_.node);
  emcy.dlc = 8;
  emcy.data[0] = static_cast<std::uint8_t>(kEmcyCommunication);
  emcy.data[1] = static_cast<std::uint8_t>(kEmcyCommunication >> 8);
  emcy.data[2] = 0x11;  // error register: generic + communication
  out.push(emcy);
  switch (abort_option_) {
    case 1: machine_.fault(); break;
    case 2: machine_.on_controlword(cw::kDisableVoltage); break;
    case 3: machine_.on_controlword(cw::kQuickStop); break;
    default: return;  // 0: no action
  }
  force_n_ = 0.0;
  target_permille_ = 0;
  settle_machine();
}

// RT-safe.
void VirtualDrive::on_idle(std::int64_t t_ns, Outbox& out) noexcept {
  advance_to(t_ns);
  const auto limit_ns = static_cast<std::int64_t>(config_.watchdog_periods) * cycle_period_us_ * 1000;
  if (machine_.torque_enabled() && synced_ && t_ns - last_sync_ns_ > limit_ns) {
    trip_silence_ns_ = t_ns - last_sync_ns_;
    abort_connection(out);
    synced_ = false;  // one reaction per loss
  }
  settle_machine();
}

// RT-safe.
void VirtualDrive::on_frame(const CanFrame& f, std::int64_t t_ns, Outbox& out) noexcept {
  advance_to(t_ns);
  if (f.id == kCobNmt && f.dlc == 2 && (f.data[1] == 0 || f.data[1] == config_.node)) {
    switch (static_cast<NmtCommand>(f.data[0])) {
      case NmtCommand::start: nmt_ = Nmt::operational; break;
      case NmtCommand::stop: nmt_ = Nmt::stopped; machine_.on_controlword(cw::kDisableVoltage); break;
      case NmtCommand::pre_operational: nmt_ = Nmt::pre_operational; break;
      case NmtCommand::reset_node:
      case NmtCommand::reset_communication:
        nmt_ = Nmt::pre_operational;
        machine_.on_controlword(cw::kDisableVoltage);
        break;
      default: ++unexpected_; break;
    }
    settle_machine();
    return;
  }
  if (f.id == kCobSync && f.dlc == 0) {
    if (nmt_ == Nmt::operational) on_sync(t_ns, out);
    return;
  }
  if (const auto sdo = parse_sdo_request(f, config_.node)) {
    if (nmt_ != Nmt::stopped) on_sdo(*sdo, out);
    return;
  }
  if (const auto rpdo = decode_rpdo1(f, config_.node)) {
    if (nmt_ != Nmt::operational || !mapped(rpdo1_map_, rpdo1_count_, kRpdo1Map)) {
      ++unexpected_;
      return;
    }
    machine_.on_controlword(rpdo->controlword);
    target_permille_ = rpdo->target_torque_permille;
    rpdo_at_sync_ = syncs_;
    settle_machine();
    return;
  }
  ++unexpected_;  // not for this node, or not a frame this drive knows
}

// RT-safe. Samples the table at the SYNC, answers with the TPDOs, and applies the target torque received since
// the last SYNC for the next interval.
void VirtualDrive::on_sync(std::int64_t t_ns, Outbox& out) noexcept {
  ++syncs_;
  const double span_s = static_cast<double>(t_ns - last_sync_ns_) * 1e-9;
  const double applied_n = synced_ && span_s > 0.0 ? impulse_n_s_ / span_s : force_n_;
  if (machine_.torque_enabled() && syncs_ > rpdo_at_sync_ + static_cast<std::uint64_t>(config_.watchdog_periods)) {
    trip_silence_ns_ = 0;
    abort_connection(out);  // the commands stopped while the SYNC goes on
  }
  settle_machine();
  const bool torque = machine_.torque_enabled() && mode_ == kModeCyclicSynchronousTorque;
  const auto limit = static_cast<std::int16_t>(std::min<int>(max_torque_permille_, 32767));
  const std::int16_t target = std::clamp<std::int16_t>(target_permille_, static_cast<std::int16_t>(-limit), limit);
  force_n_ = torque ? config_.scaling.newtons(target) : 0.0;
  impulse_n_s_ = 0.0;
  last_sync_ns_ = t_ns;
  synced_ = true;
  if (mapped(tpdo1_map_, tpdo1_count_, kTpdo1Map)) {
    out.push(encode(Tpdo1{machine_.statusword(), config_.scaling.counts(table_.position_m())}, config_.node));
  }
  if (mapped(tpdo2_map_, tpdo2_count_, kTpdo2Map)) {
    const double v_counts = table_.velocity_mps() * config_.scaling.counts_per_m();
    out.push(encode(Tpdo2{static_cast<std::int32_t>(std::llround(std::clamp(v_counts, -2.1e9, 2.1e9))),
                          config_.scaling.permille(applied_n)},
                    config_.node));
  }
  if (mapped(tpdo3_map_, tpdo3_count_, kTpdo3Map)) {
    out.push(encode(Tpdo3{static_cast<std::int32_t>(std::lround(table_.friction_force_n(force_n_) * 1e3))}, config_.node));
  }
}

// RT-safe. The object dictionary, as far as tribo's bridge uses it.
void VirtualDrive::on_sdo(const SdoRequest& r, Outbox& out) noexcept {
  const std::uint8_t node = config_.node;
  auto done = [&] { out.push(sdo_download_done(node, r.index, r.sub)); };
  auto data = [&](std::uint32_t v, std::uint8_t size) { out.push(sdo_upload_data(node, r.index, r.sub, v, size)); };
  auto abort = [&](std::uint32_t code) { out.push(sdo_abort(node, r.index, r.sub, code)); };
  auto mapping = [&](auto& map, std::uint8_t& count, const auto& want) {
    if (!r.download) {
      if (r.sub == 0) return data(count, 1);
      if (r.sub <= map.size()) return data(map[r.sub - 1u], 4);
      return abort(kAbortNoObject);
    }
    if (r.sub == 0) {
      if (r.value > map.size()) return abort(kAbortValueRange);
      count = static_cast<std::uint8_t>(r.value);
      return done();
    }
    if (r.sub > map.size() || r.value != want[r.sub - 1u]) return abort(kAbortMapping);
    map[r.sub - 1u] = r.value;
    return done();
  };
  switch (r.index) {
    case od::kControlword:
      if (!r.download) return data(0, 2);
      machine_.on_controlword(static_cast<std::uint16_t>(r.value));
      settle_machine();
      return done();
    case od::kStatusword:
      if (r.download) return abort(kAbortCommand);
      return data(machine_.statusword(), 2);
    case od::kModesOfOperation:
      if (!r.download) return data(static_cast<std::uint8_t>(mode_), 1);
      if (static_cast<std::int8_t>(r.value) != kModeCyclicSynchronousTorque) return abort(kAbortValueRange);
      mode_ = kModeCyclicSynchronousTorque;
      return done();
    case od::kModesDisplay:
      if (r.download) return abort(kAbortCommand);
      return data(static_cast<std::uint8_t>(mode_), 1);
    case od::kAbortConnectionOption:
      if (!r.download) return data(static_cast<std::uint16_t>(abort_option_), 2);
      if (static_cast<std::int16_t>(r.value) < 0 || static_cast<std::int16_t>(r.value) > 3) return abort(kAbortValueRange);
      abort_option_ = static_cast<std::int16_t>(r.value);
      return done();
    case od::kQuickStopOption:
      if (!r.download) return data(static_cast<std::uint16_t>(quick_stop_option_), 2);
      if (static_cast<std::int16_t>(r.value) < 0 || static_cast<std::int16_t>(r.value) > 8) return abort(kAbortValueRange);
      quick_stop_option_ = static_cast<std::int16_t>(r.value);
      machine_.set_quick_stop_option(quick_stop_option_);
      return done();
    case od::kMaxTorque:
      if (!r.download) return data(max_torque_permille_, 2);
      max_torque_permille_ = static_cast<std::uint16_t>(r.value);
      return done();
    case od::kCommCyclePeriod:
      if (!r.download) return data(cycle_period_us_, 4);
      if (r.value == 0) return abort(kAbortValueRange);
      cycle_period_us_ = r.value;
      return done();
    case od::kPositionActual:
      if (r.download) return abort(kAbortCommand);
      return data(static_cast<std::uint32_t>(config_.scaling.counts(table_.position_m())), 4);
    case od::kRpdo1Mapping: return mapping(rpdo1_map_, rpdo1_count_, kRpdo1Map);
    case od::kTpdo1Mapping: return mapping(tpdo1_map_, tpdo1_count_, kTpdo1Map);
    case od::kTpdo2Mapping: return mapping(tpdo2_map_, tpdo2_count_, kTpdo2Map);
    case od::kTpdo3Mapping: return mapping(tpdo3_map_, tpdo3_count_, kTpdo3Map);
    case od::kSimulatedFriction:
      if (r.download) return abort(kAbortCommand);
      return data(static_cast<std::uint32_t>(std::lround(table_.friction_force_n(force_n_) * 1e3)), 4);
    default: return abort(kAbortNoObject);
  }
}

}  // namespace tribo::drive
