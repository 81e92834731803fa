// tribo-drive-bridge: a real servo drive behind the same DDS face, QoS and fault behaviour as tribo-plant-sim,
// so a user swaps one for the other while the controller runs. It is the CANopen master of run.axes CiA 402
// drives on one bus (axis a is node drive.node_id + a) in cyclic synchronous torque mode, over UDP (gateways,
// tribo-virtual-drive) or SocketCAN. Each period its clock thread (SCHED_FIFO) sends every drive's RPDO1
// (controlword, target torque), one SYNC, reads every drive's TPDO1/TPDO2 (statusword, position, velocity, torque
// actual) and publishes one MachineState with every axis. Each axis's commands pass a CommandGuard as the
// plant-sim's. A drive fault, quick stop or loss of operation enabled zeroes the
// torque and latches until `tribo enable plant`, which resets the fault (rising edge of controlword bit 7) and
// walks the drive back to operation enabled. If a drive stops answering, no state is published: the
// controller's watchdog sees a lost plant.
#include <fastdds/dds/publisher/DataWriter.hpp>

#include <atomic>
#include <cmath>
#include <algorithm>
#include <limits>
#include <memory>
#include <optional>
#include <thread>
#include <vector>

#include "process.hpp"
#include "tribo/adapters/plant_server.hpp"
#include "tribo/common/alloc_counter.hpp"
#include "tribo/common/time.hpp"
#include "tribo/dds/node.hpp"
#include "tribo/dds/participant.hpp"
#include "tribo/dds/topics.hpp"
#include "tribo/drive/drive_master.hpp"

namespace {
using namespace tribo;

// The plant server's backend: the drives on their bus, one command guard per axis. What the clock thread knows of
// the drives' states and silences it leaves in atomics for the bridge's reporter thread.
class Drives {
 public:
  // Setup. checks: each axis's command guard's configuration; tpdo_wait_us: how long a SYNC waits for the TPDOs.
  Drives(drive::DriveBus& bus, const std::vector<drive::DriveMaster>& masters, const guard::GuardConfig& checks,
         int tpdo_wait_us)
      : bus_(bus), masters_(masters), tpdo_wait_us_(tpdo_wait_us), guards_(masters.size(), guard::CommandGuard(checks)),
        was_enabled_(masters.size(), 0), forces_(masters.size(), 0.0), enables_(new bool[masters.size()]()),
        samples_(masters.size()), drive_state_(masters.size()) {
    for (auto& d : drive_state_) d.store(-1);
  }

  // RT-safe, all (adapters/plant_server.hpp says when each runs).
  void command(const guard::CommandEvent& ev, std::uint64_t next_seq) noexcept { guards_[ev.axis].command(ev, next_seq); }
  void hold(unsigned axis, std::int64_t, std::uint64_t) noexcept { guards_[axis].hold(); }
  void clear(unsigned axis, std::int64_t, std::uint64_t next_seq) noexcept {
    guards_[axis].clear_fault(next_seq);
    was_enabled_[axis] = 0;
  }
  void overrun(std::int64_t, tribo::dds::CommandInbox&) noexcept {}  // the drives' own watchdogs act
  // One SYNC: every drive's command out, every drive's TPDOs in. false if a drive did not answer: no whole machine
  // to publish, and the controller's watchdog notices a silent plant.
  bool sample(std::int64_t, std::uint64_t seq, tribo::dds::AxisReport* out) noexcept {
    const std::size_t axes = masters_.size();
    for (std::size_t a = 0; a < axes; ++a) {
      forces_[a] = guards_[a].force_n();
      enables_[a] = !guards_[a].latched();
    }
    bus_.cycle(forces_.data(), enables_.get(), tpdo_wait_us_, samples_.data());
    bool fresh = true;
    for (std::size_t a = 0; a < axes; ++a) {
      const drive::DriveSample& s = samples_[a];
      drive_state_[a].store(s.state_known ? static_cast<int>(s.state) : -1, std::memory_order_relaxed);
      if (!s.fresh && fresh) silent_node.store(masters_[a].node(), std::memory_order_relaxed);
      fresh = fresh && s.fresh;
    }
    if (!fresh) {
      silent_periods.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    silent_periods.store(0, std::memory_order_relaxed);
    for (std::size_t a = 0; a < axes; ++a) {
      const drive::DriveSample& s = samples_[a];
      guard::CommandGuard& guard = guards_[a];
      const bool operating = s.state_known && s.state == drive::State::operation_enabled;
      if (operating) was_enabled_[a] = 1;
      // It left operation enabled on its own (fault, quick stop): zero torque, latched until an operator enable.
      if (was_enabled_[a] && !operating && enables_[a]) guard.latch(guard::kFaultDrive);
      guard.on_sample(seq);
      std::uint32_t flags = guard.fault_flags();
      if (!operating) flags |= guard::kFaultDrive;
      out[a] = tribo::dds::AxisReport{s.position_m, s.velocity_mps, s.applied_force_n, s.true_friction_n, flags,
                                      guard.answered_seq(), guard.command_latency_ns(), guard.commands_missed(),
                                      guard.commands_rejected(), guard.command_source()};
    }
    return true;
  }
  void note_published(std::uint64_t seq, std::int64_t at_ns) noexcept {
    for (auto& guard : guards_) guard.note_published(seq, at_ns);
  }
  const guard::CommandGuard& guard(unsigned axis) const noexcept { return guards_[axis]; }

  // Non-RT, after the server stopped: disable voltage on every drive.
  void leave_safe(int wait_us) noexcept {
    for (std::size_t a = 0; a < masters_.size(); ++a) enables_[a] = false;
    std::fill(forces_.begin(), forces_.end(), 0.0);
    bus_.cycle(forces_.data(), enables_.get(), wait_us, samples_.data());
  }
  // For the reporter: the CiA 402 state of axis a (-1: not one), and the drives' silence.
  int drive_state(unsigned axis) const noexcept { return drive_state_[axis].load(std::memory_order_relaxed); }
  std::atomic<std::uint64_t> silent_periods{0};
  std::atomic<int> silent_node{-1};

 private:
  drive::DriveBus& bus_;
  const std::vector<drive::DriveMaster>& masters_;
  const int tpdo_wait_us_;
  std::vector<guard::CommandGuard> guards_;
  // Per axis, sized here: the drive reached operation enabled since the last operator enable; this period's
  // forces, enables and samples; the state for the log.
  std::vector<char> was_enabled_;
  std::vector<double> forces_;
  std::unique_ptr<bool[]> enables_;
  std::vector<drive::DriveSample> samples_;
  std::vector<std::atomic<int>> drive_state_;
};

}  // namespace

int main(int argc, char** argv) {
  tribo::apps::Process process("drive-bridge",
      "tribo-drive-bridge: a CiA 402 servo drive (CANopen over UDP or SocketCAN) as a tribo plant");
  CLI::App& app = process.app();
  const tribo::dds::CommonOptions& common = process.common();
  double duration_s = 0.0;
  app.add_option("--duration", duration_s, "stop after this many seconds (0: until SIGINT/SIGTERM)");
  using namespace tribo;
  namespace msg = tribo::msg;
  return process.run(argc, argv, [&](const Params& params) {
    const auto axes = static_cast<unsigned>(params.run.axes);
    if (params.drive.node_id + params.run.axes - 1 > 127) {
      throw std::invalid_argument("drive.node_id + run.axes - 1 = " +
                                  std::to_string(params.drive.node_id + params.run.axes - 1) +
                                  " is beyond the last CANopen node id, 127: axis a is node drive.node_id + a");
    }
    const drive::DriveScaling scaling{params.drive.counts_per_rev, params.drive.pitch_m, params.drive.gear_ratio,
                                      params.drive.rated_torque_nm};
    drive::MasterConfig mc;
    mc.period_s = params.rt.period_s;
    mc.abort_connection_option = params.drive.abort_connection_option;
    mc.quick_stop_option = params.drive.quick_stop_option;
    mc.max_torque_permille = params.drive.max_torque_permille;
    mc.simulated_friction = params.drive.simulated_friction == param::OnOff::on;
    auto mapping = [](const std::string& key, const std::string& text) {
      std::string why;
      const auto m = drive::parse_pdo_map(text, why);
      if (!m) throw std::invalid_argument(key + ": " + why);
      return *m;
    };
    mc.rpdo1 = mapping("drive.rpdo1", params.drive.rpdo1);
    mc.tpdo1 = mapping("drive.tpdo1", params.drive.tpdo1);
    mc.tpdo2 = mapping("drive.tpdo2", params.drive.tpdo2);
    // SCHED_FIFO from the start, as the plant-sim (plant_main.cpp says why); the teardown is demoted.
    const RtRequest rt = tribo::apps::plant_realtime(params.rt);
    RtOutcome outcome = apply_realtime(rt);

    auto transport = params.drive.transport == drive::TransportKind::socketcan ? drive::open_socketcan(params.drive.can_interface)
                                                          : drive::open_udp(params.drive.local_port, params.drive.peer);
    // One drive per axis on the one transport: axis a is node drive.node_id + a.
    std::vector<drive::DriveMaster> masters;
    masters.reserve(axes);
    std::vector<drive::DriveMaster*> bus_masters;
    for (unsigned a = 0; a < axes; ++a) {
      mc.node = static_cast<std::uint8_t>(params.drive.node_id + static_cast<int>(a));
      masters.emplace_back(*transport, mc, scaling);
      masters.back().configure();
      bus_masters.push_back(&masters.back());
      spdlog::info("axis {}: drive node {} over {} configured: cyclic synchronous torque, abort connection option "
                   "{}, quick stop option {}, {:.4f} N per mille of rated torque", a, mc.node,
                   param::choice_name(params.drive.transport), params.drive.abort_connection_option, params.drive.quick_stop_option,
                   scaling.newton_per_permille());
    }
    drive::DriveBus bus(*transport, bus_masters.data(), bus_masters.size());

    const auto machine = static_cast<std::uint32_t>(params.run.machine);
    tribo::dds::CommandInbox inbox(machine, axes);
    tribo::dds::RequestInbox requests(machine, axes, msg::TARGET_PLANT);
    tribo::dds::Participant participant(params.run.domain_id, params.run.network,
                                        common.qos_file.empty() ? tribo::dds::default_qos_file() : common.qos_file,
                                        "tribo-drive-bridge", tribo::dds::security_for(common, "bridge"));
    auto* state_writer = participant.writer(tribo::dds::kMachineStateTopic, tribo::dds::kCyclicWriterProfile);
    if (mc.simulated_friction) {
      // tribo-virtual-drive's tables come from the same plant.* parameters: publish their truth for the report.
      auto* profile_writer = participant.writer(tribo::dds::kFrictionProfileTopic, tribo::dds::kLatchedWriterProfile);
      for (unsigned a = 0; a < axes; ++a) {
        msg::FrictionProfile prof = tribo::dds::to_msg(plant_profile(params.plant, a), machine, a, msg::PROFILE_TRUE,
                                                       params.plant.c);
        profile_writer->write(&prof);
      }
    }
    inbox.trust(participant.announced_writers());  // a plant obeys only its machine's controllers
    auto* command_reader =
        participant.reader(machine, tribo::dds::kMachineCommandTopic, tribo::dds::kCommandReaderProfile, &inbox);
    participant.reader(tribo::dds::kOperatorRequestTopic, tribo::dds::kRequestReaderProfile, &requests);
    const auto period_ns = s_to_ns(params.rt.period_s);
    const int wait_us = static_cast<int>(period_ns * 6 / 10 / 1000);
    // Lockstep (adapters/lockstep.hpp; tribo-virtual-drive keeps the same clock, counting SYNCs): state 0 is
    // sampled a period after the start.
    tribo::dds::PlantClock plant_clock(params.plant, params.rt.period_s,
                                       tribo::first_tick_ns(tribo::now_ns(), period_ns, params.rt.plant_phase, 21));
    // How long a SYNC waits for the drives' TPDOs: 0.6 of the period, or in lockstep the tick's timeout (a drive's
    // answer is part of the loop then: a virtual drive stalled for 2 ms lost its tick, 2 of 8000 beside the stall
    // injector).
    const int tpdo_wait_us = plant_clock.lockstep() ? static_cast<int>(plant_clock.tick_timeout_ns() / 1000) : wait_us;
    spdlog::info("{} clock", plant_clock.name(params.plant.lockstep_timeout_s));
    Drives drives(bus, masters,
                  guard::GuardConfig{params.plant.force_limit_n, kWatchdogPeriods,
                                     params.plant.latch_faults == param::OnOff::on},
                  tpdo_wait_us);
    tribo::dds::FaultReporter faults([&participant](std::uint64_t id) { return participant.describe_writer(id); },
                                     &inbox.refusals(), axes, machine);
    std::atomic<bool> done{false};
    std::thread reporter([&] {  // non-RT: the drives' state changes and silences
      make_thread_normal();
      std::vector<int> shown(axes, -2);
      bool silent_shown = false;
      while (!done.load()) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        for (unsigned a = 0; a < axes; ++a) {
          const int s = drives.drive_state(a);
          if (s != shown[a]) {
            spdlog::info("drive{}: {}", axes > 1 ? fmt::format(" of axis {}", a) : std::string(),
                         s < 0 ? "statusword not a CiA 402 state" : drive::state_name(static_cast<drive::State>(s)));
          }
          shown[a] = s;
        }
        const bool silent = drives.silent_periods.load() > 0;
        if (silent && !silent_shown) {
          spdlog::warn("drive node {}: no TPDO for {} periods: no machine state published", drives.silent_node.load(),
                       drives.silent_periods.load());
        }
        if (!silent && silent_shown) spdlog::info("drives: answering again");
        silent_shown = silent;
      }
    });
    tribo::dds::PlantServer<Drives> server(drives, {inbox, requests, state_writer, command_reader, faults},
                                           plant_clock, machine, axes, msg::SOURCE_DRIVE, duration_s);
    // Under systemd: ready once the clock runs (the drives' state follows), fed while it runs.
    server.run(rt, outcome, "starting the drives' clock", "sending SYNC every period and publishing the drives' state");
    drives.leave_safe(wait_us);  // disable voltage
    done.store(true);
    reporter.join();
    std::uint64_t late = 0, unexpected = bus.unexpected_frames(), emergencies = 0;
    std::uint16_t last_emcy = 0;
    for (const auto& m : masters) {
      late += m.late_frames();
      unexpected += m.unexpected_frames();
      emergencies += m.emergencies();
      if (m.emergencies() > 0) last_emcy = m.last_emergency_code();
    }
    spdlog::info("stopped after {} states; {} late wake-ups, {} ticks skipped; drives: {} late frames dropped, {} "
                 "unexpected frames, {} malformed datagrams, {} EMCY (last 0x{:04X}); {} heap allocations inside "
                 "cycles", server.states(), server.ticks_late(), server.ticks_skipped(), late, unexpected,
                 transport->malformed(), emergencies, last_emcy, tribo::cycle_allocations());
    if (plant_clock.lockstep()) {
      spdlog::info("{} lockstep ticks in {:.3f} s of wall time ({:.0f} ticks/s), {} of them without their command "
                   "within {} s", server.ticks(), plant_clock.wall_s(),
                   static_cast<double>(server.ticks()) / plant_clock.wall_s(), plant_clock.timeouts(),
                   params.plant.lockstep_timeout_s);
    }
    return 0;
  });
}
