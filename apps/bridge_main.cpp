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
#include "tribo/adapters/lockstep.hpp"
#include "tribo/adapters/plant_node.hpp"
#include "tribo/common/alloc_counter.hpp"
#include "tribo/common/liveness.hpp"
#include "tribo/common/resources.hpp"
#include "tribo/common/signals.hpp"
#include "tribo/common/time.hpp"
#include "tribo/dds/node.hpp"
#include "tribo/dds/participant.hpp"
#include "tribo/dds/service.hpp"
#include "tribo/dds/topics.hpp"
#include "tribo/drive/drive_master.hpp"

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
    tribo::dds::RequestInbox requests(axes, msg::TARGET_PLANT);
    tribo::dds::Participant participant(params.run.domain_id,
                                        common.qos_file.empty() ? tribo::dds::default_qos_file() : common.qos_file,
                                        "tribo-drive-bridge", tribo::dds::security_for(common, "bridge"));
    auto* state_writer = participant.writer(tribo::dds::kMachineStateTopic, tribo::dds::kCyclicWriterProfile);
    if (mc.simulated_friction) {
      // tribo-virtual-drive's tables come from the same plant.* parameters: publish their truth for the report.
      auto* profile_writer = participant.writer(tribo::dds::kFrictionProfileTopic, tribo::dds::kLatchedWriterProfile);
      for (unsigned a = 0; a < axes; ++a) {
        msg::FrictionProfile prof = tribo::dds::to_msg(plant_profile(params.plant, a), a, msg::PROFILE_TRUE, params.plant.c);
        profile_writer->write(&prof);
      }
    }
    inbox.trust(participant.announced_writers());  // a plant obeys only its machine's controllers
    auto* command_reader =
        participant.reader(tribo::dds::kMachineCommandTopic, tribo::dds::kCommandReaderProfile, &inbox);
    participant.reader(tribo::dds::kOperatorRequestTopic, tribo::dds::kRequestReaderProfile, &requests);
    std::vector<guard::CommandGuard> guards(
        axes, guard::CommandGuard(guard::GuardConfig{params.plant.force_limit_n, kWatchdogPeriods,
                                                     params.plant.latch_faults == param::OnOff::on}));
    msg::MachineState state;
    state.machine(machine);
    state.source(msg::SOURCE_DRIVE);
    state.axes().resize(axes);
    for (auto& a : state.axes()) a.true_friction_n(std::numeric_limits<double>::quiet_NaN());
    state_writer->register_instance(&state);

    ResourceSampler resources;
    tribo::dds::FaultReporter faults([&participant](std::uint64_t id) { return participant.describe_writer(id); },
                                     &inbox.refusals(), axes, machine);
    tribo::dds::SourceTracker sources;
    std::vector<std::atomic<int>> drive_state(axes);
    for (auto& d : drive_state) d.store(-1);
    std::atomic<std::uint64_t> silent_periods{0};
    std::atomic<int> silent_node{-1};
    std::atomic<bool> done{false};
    std::thread reporter([&] {  // non-RT: the drives' state changes and silences
      make_thread_normal();
      std::vector<int> shown(axes, -2);
      bool silent_shown = false;
      while (!done.load()) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        for (unsigned a = 0; a < axes; ++a) {
          const int s = drive_state[a].load();
          if (s != shown[a]) {
            spdlog::info("drive{}: {}", axes > 1 ? fmt::format(" of axis {}", a) : std::string(),
                         s < 0 ? "statusword not a CiA 402 state" : drive::state_name(static_cast<drive::State>(s)));
          }
          shown[a] = s;
        }
        const bool silent = silent_periods.load() > 0;
        if (silent && !silent_shown) {
          spdlog::warn("drive node {}: no TPDO for {} periods: no machine state published", silent_node.load(),
                       silent_periods.load());
        }
        if (!silent && silent_shown) spdlog::info("drives: answering again");
        silent_shown = silent;
      }
    });

    const auto period_ns = s_to_ns(params.rt.period_s);
    const int wait_us = static_cast<int>(period_ns * 6 / 10 / 1000);
    std::int64_t tick_ns = tribo::now_ns() + 20 * period_ns;
    const std::int64_t end_ns = tick_ns + static_cast<std::int64_t>(duration_s * 1e9);
    // Lockstep (adapters/lockstep.hpp; tribo-virtual-drive keeps the same clock, counting SYNCs): state 0 is
    // sampled a period after the start.
    tribo::dds::PlantClock plant_clock(params.plant, params.rt.period_s, tick_ns + period_ns);
    const bool lockstep = plant_clock.lockstep();
    // How long a SYNC waits for the drives' TPDOs: 0.6 of the period, or in lockstep the tick's timeout (a drive's
    // answer is part of the loop then: a virtual drive stalled for 2 ms lost its tick, 2 of 8000 beside the stall
    // injector).
    const int tpdo_wait_us = lockstep ? static_cast<int>(plant_clock.tick_timeout_ns() / 1000) : wait_us;
    plant_clock.describe(state);
    spdlog::info("{} clock", plant_clock.name(params.plant.lockstep_timeout_s));
    std::uint64_t seq = 0;
    std::uint64_t ticks_late = 0;
    // Per axis, sized here: the drive reached operation enabled since the last operator enable; this period's
    // forces, enables and samples.
    std::vector<char> was_enabled(axes, 0);
    std::vector<double> forces(axes, 0.0);
    std::unique_ptr<bool[]> enables(new bool[axes]());
    std::vector<drive::DriveSample> samples(axes);
    promote_threads(rt, outcome);  // this clock thread and Fast DDS's; not the reporters and resource sampler
    tribo::dds::log_realtime_outcome(outcome, rt);
    // Under systemd: ready once the clock runs (the drives' state follows), fed while it runs.
    CycleLiveness clock;
    const tribo::dds::ServiceNotifier service(
        clock, [&clock] { return clock.beats() > 0; }, "starting the drives' clock",
        "sending SYNC every period and publishing the drives' state");
    // RT-safe: a command, into its axis's guard (before state `seq` is sampled).
    auto apply = [&](const guard::CommandEvent& ev) { guards[ev.axis].command(ev, seq); };
    plant_clock.start(state_writer, command_reader, inbox);  // lockstep: once a controller and a state reader are there
    // The cycle. RT-safe: no allocation, no locks; syscalls: clock reads, clock_nanosleep, sendto/ppoll/recvfrom,
    // the DDS write.
    while (!stop_requested() && (duration_s <= 0.0 || tick_ns < end_ns)) {
      if (lockstep) {
        if (seq > 0) plant_clock.wait_for_answer(inbox, seq - 1, axes, apply);
        tick_ns += period_ns;
        plant_clock.pace(tick_ns);
      } else {
        tick_ns += period_ns;
        sleep_until_ns(tick_ns);
      }
      clock.beat();
      // The first state published allocates its history slot inside Fast DDS: counted from the second on.
      std::optional<CycleAllocationScope> count_allocations;
      if (seq > 0) count_allocations.emplace();
      const std::int64_t wake_latency_ns = lockstep ? 0 : tribo::now_ns() - tick_ns;
      if (wake_latency_ns > period_ns) {
        tick_ns += (wake_latency_ns / period_ns) * period_ns;
        ++ticks_late;
      }
      const std::uint64_t disable = requests.disable.exchange(0, std::memory_order_relaxed);
      const std::uint64_t enable = requests.enable.exchange(0, std::memory_order_relaxed);
      for (unsigned a = 0; a < axes; ++a) {
        if (disable & (1ULL << a)) guards[a].hold();
        if (enable & (1ULL << a)) {
          guards[a].clear_fault(seq);
          was_enabled[a] = 0;
        }
      }
      guard::CommandEvent ev;
      while (!lockstep && inbox.queue().peek(ev) && ev.arrival_ns <= tick_ns) {
        apply(ev);
        inbox.queue().drop_front();
      }
      if (lockstep) plant_clock.drain(inbox, apply);  // late answers, or another writer's
      for (unsigned a = 0; a < axes; ++a) {
        forces[a] = guards[a].force_n();
        enables[a] = !guards[a].latched();
      }
      bus.cycle(forces.data(), enables.get(), tpdo_wait_us, samples.data());
      bool fresh = true;
      for (unsigned a = 0; a < axes; ++a) {
        const drive::DriveSample& s = samples[a];
        drive_state[a].store(s.state_known ? static_cast<int>(s.state) : -1, std::memory_order_relaxed);
        if (!s.fresh && fresh) silent_node.store(masters[a].node(), std::memory_order_relaxed);
        fresh = fresh && s.fresh;
      }
      if (!fresh) {
        silent_periods.fetch_add(1, std::memory_order_relaxed);
        continue;  // no whole machine to publish: the controller's watchdog notices a silent drive
      }
      silent_periods.store(0, std::memory_order_relaxed);
      std::uint32_t all_flags = 0;
      for (unsigned a = 0; a < axes; ++a) {
        const drive::DriveSample& s = samples[a];
        guard::CommandGuard& guard = guards[a];
        const bool operating = s.state_known && s.state == drive::State::operation_enabled;
        if (operating) was_enabled[a] = 1;
        // It left operation enabled on its own (fault, quick stop): zero torque, latched until an operator enable.
        if (was_enabled[a] && !operating && enables[a]) guard.latch(guard::kFaultDrive);
        guard.on_sample(seq);
        std::uint32_t flags = guard.fault_flags();
        if (!operating) flags |= guard::kFaultDrive;
        msg::AxisState& axis = state.axes()[a];
        axis.position_m(s.position_m);
        axis.velocity_mps(s.velocity_mps);
        axis.applied_force_n(s.applied_force_n);
        axis.true_friction_n(s.true_friction_n);
        axis.fault_flags(flags);
        axis.answered_seq(guard.answered_seq());
        axis.command_latency_ns(guard.command_latency_ns());
        axis.commands_missed(guard.commands_missed());
        axis.commands_rejected(guard.commands_rejected());
        axis.command_source(guard.command_source());
        sources.update(faults, a, guard.command_source(), seq);
        all_flags |= flags;
      }
      state.seq(seq);
      state.sample_time_ns(tick_ns);
      state.commands_refused(inbox.refusals().total());
      state.wake_latency_ns(wake_latency_ns);
      state.ticks_late(ticks_late);
      state.cpu_time_ms(resources.cpu_time_ms());
      state.rss_kib(resources.rss_kib());
      state.minor_faults(resources.minor_faults());
      const std::int64_t publish_ns = tribo::now_ns();
      state.publish_time_ns(publish_ns);
      // The command latency is counted on the plant's clock: wall time in realtime, the modelled delay in lockstep.
      for (auto& guard : guards) guard.note_published(seq, lockstep ? tick_ns : publish_ns);
      state_writer->write(&state);
      faults.flags.store(all_flags, std::memory_order_relaxed);
      faults.note_guards(guards, [](const guard::CommandGuard& g) -> const guard::CommandGuard& { return g; });
      ++seq;
    }
    // Leave the drives safe: disable voltage.
    for (unsigned a = 0; a < axes; ++a) enables[a] = false;
    std::fill(forces.begin(), forces.end(), 0.0);
    bus.cycle(forces.data(), enables.get(), wait_us, samples.data());
    demote_threads();  // the teardown runs below the loops still running on this CPU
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
    spdlog::info("stopped after {} states; {} late wake-ups; drives: {} late frames dropped, {} unexpected frames, "
                 "{} malformed datagrams, {} EMCY (last 0x{:04X}); {} heap allocations inside cycles", seq,
                 ticks_late, late, unexpected, transport->malformed(), emergencies, last_emcy,
                 tribo::cycle_allocations());
    if (lockstep) {
      spdlog::info("{} lockstep ticks in {:.3f} s of wall time ({:.0f} ticks/s), {} of them without their command "
                   "within {} s", seq, plant_clock.wall_s(), static_cast<double>(seq) / plant_clock.wall_s(),
                   plant_clock.timeouts(), params.plant.lockstep_timeout_s);
    }
    return 0;
  });
}
