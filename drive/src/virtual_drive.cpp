#include "tribo/drive/virtual_drive.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "tribo/common/time.hpp"

namespace tribo::drive {
namespace {
constexpr std::uint16_t kEmcyCommunication = 0x8130;  // CiA 301: life guard / heartbeat error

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
  const double dt = ns_to_s(t_ns - t_ns_);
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
  if (f.id == cob_rpdo1(config_.node)) {
    ProcessData d;
    d.target_torque = target_permille_;
    if (nmt_ != Nmt::operational || rpdo1_.count == 0 || !unpack(rpdo1_, f, d)) {
      ++unexpected_;
      return;
    }
    if (rpdo1_.contains(od::kControlword)) machine_.on_controlword(d.controlword);
    target_permille_ = d.target_torque;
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
  const double span_s = ns_to_s(t_ns - last_sync_ns_);
  const double applied_n = synced_ && span_s > 0.0 ? impulse_n_s_ / span_s : force_n_;
  if (machine_.torque_enabled() && syncs_ > rpdo_at_sync_ + static_cast<std::uint64_t>(config_.watchdog_periods)) {
    trip_silence_ns_ = 0;
    abort_connection(out);  // the commands stopped while the SYNC goes on
  }
  if (std::fabs(table_.velocity_mps()) > config_.max_speed_mps && machine_.state() != State::fault &&
      machine_.state() != State::fault_reaction_active) {
    ++overspeed_trips_;  // a drive's overspeed error: fault reaction, torque off
    machine_.fault();
  }
  settle_machine();
  const bool torque = machine_.torque_enabled() && mode_ == kModeCyclicSynchronousTorque;
  const auto limit = static_cast<std::int16_t>(std::min<int>(max_torque_permille_, 32767));
  const std::int16_t target = std::clamp<std::int16_t>(target_permille_, static_cast<std::int16_t>(-limit), limit);
  force_n_ = torque ? config_.scaling.newtons(target) : 0.0;
  impulse_n_s_ = 0.0;
  last_sync_ns_ = t_ns;
  synced_ = true;
  ProcessData d;
  d.statusword = machine_.statusword();
  d.position = config_.scaling.counts(table_.position_m());
  const double v_counts = table_.velocity_mps() * config_.scaling.counts_per_m();
  d.velocity = static_cast<std::int32_t>(std::llround(std::clamp(v_counts, -2.1e9, 2.1e9)));
  d.torque_actual = config_.scaling.permille(applied_n);
  d.simulated_friction = static_cast<std::int32_t>(std::lround(table_.friction_force_n(force_n_) * 1e3));
  const std::uint32_t cobs[3] = {cob_tpdo1(config_.node), cob_tpdo2(config_.node), cob_tpdo3(config_.node)};
  for (std::size_t i = 0; i < tpdo_.size(); ++i) {
    if (tpdo_[i].count > 0) out.push(pack(tpdo_[i], d, cobs[i]));
  }
}

// RT-safe. The object dictionary, as far as tribo's bridge uses it.
void VirtualDrive::on_sdo(const SdoRequest& r, Outbox& out) noexcept {
  const std::uint8_t node = config_.node;
  auto done = [&] { out.push(sdo_download_done(node, r.index, r.sub)); };
  auto data = [&](std::uint32_t v, std::uint8_t size) { out.push(sdo_upload_data(node, r.index, r.sub, v, size)); };
  auto abort = [&](std::uint32_t code) { out.push(sdo_abort(node, r.index, r.sub, code)); };
  // A mapping object: sub 0 = 0 disables the PDO, sub 1..8 = entries, sub 0 = n enables the first n (CiA 301's
  // order). An entry must be an object this drive has, at its length; the PDO at most 8 bytes.
  auto mapping = [&](PdoMap& map, bool receive) {
    if (!r.download) {
      if (r.sub == 0) return data(map.count, 1);
      if (r.sub <= map.entries.size()) return data(map.entries[r.sub - 1u].encoded(), 4);
      return abort(kAbortNoObject);
    }
    if (r.sub == 0) {
      if (r.value > map.entries.size()) return abort(kAbortValueRange);
      PdoMap enabled = map;
      enabled.count = static_cast<std::uint8_t>(r.value);
      unsigned bits = 0;
      for (std::uint8_t i = 0; i < enabled.count; ++i) bits += enabled.entries[i].bits;
      if (bits > 64) return abort(kAbortMapping);
      map.count = enabled.count;
      return done();
    }
    const MapEntry e = MapEntry::decode(r.value);
    const bool writable = e.index == od::kControlword || e.index == od::kTargetTorque;
    if (r.sub > map.entries.size() || map.count != 0 || mappable_bits(e.index, e.sub) != e.bits || e.bits == 0 ||
        writable != receive) {
      return abort(kAbortMapping);
    }
    map.entries[r.sub - 1u] = e;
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
    case od::kRpdo1Mapping: return mapping(rpdo1_, true);
    case od::kTpdo1Mapping: return mapping(tpdo_[0], false);
    case od::kTpdo2Mapping: return mapping(tpdo_[1], false);
    case od::kTpdo3Mapping: return mapping(tpdo_[2], false);
    case od::kSimulatedFriction:
      if (r.download) return abort(kAbortCommand);
      return data(static_cast<std::uint32_t>(std::lround(table_.friction_force_n(force_n_) * 1e3)), 4);
    default: return abort(kAbortNoObject);
  }
}

}  // namespace tribo::drive
