// tribo-drive-bridge: a real servo drive behind the same DDS face, QoS and fault behaviour as tribo-plant-sim,
// so a user swaps one for the other while the controller runs. It is the CANopen master of one CiA 402 drive
// (axis 0, drive.node_id) in cyclic synchronous torque mode, over UDP (gateways, tribo-virtual-drive) or
// SocketCAN. Each period its clock thread (SCHED_FIFO) sends RPDO1 (controlword, target torque) and SYNC,
// reads TPDO1/TPDO2 (statusword, position, velocity, torque actual) and publishes a MachineState of one axis. Commands pass
// the same CommandGuard as the plant-sim's. A drive fault, quick stop or loss of operation enabled zeroes the
// torque and latches until `tribo enable plant`, which resets the fault (rising edge of controlword bit 7) and
// walks the drive back to operation enabled. If the drive stops answering, no state is published: the
// controller's watchdog sees a lost plant.
#include <fastdds/dds/publisher/DataWriter.hpp>

#include <atomic>
#include <cmath>
#include <limits>
#include <optional>
#include <thread>

#include "tribo/common/alloc_counter.hpp"
#include "tribo/common/liveness.hpp"
#include "tribo/common/resources.hpp"
#include "tribo/common/signals.hpp"
#include "tribo/dds/node.hpp"
#include "tribo/dds/participant.hpp"
#include "tribo/adapters/plant_node.hpp"
#include "tribo/dds/service.hpp"
#include "tribo/dds/topics.hpp"
#include "tribo/drive/drive_master.hpp"

int main(int argc, char** argv) {
  CLI::App app{"tribo-drive-bridge: a CiA 402 servo drive (CANopen over UDP or SocketCAN) as a tribo plant"};
  tribo::dds::CommonOptions common;
  tribo::dds::add_common_options(app, common);
  double duration_s = 0.0;
  app.add_option("--duration", duration_s, "stop after this many seconds (0: until SIGINT/SIGTERM)");
  CLI11_PARSE(app, argc, argv);
  tribo::dds::setup_logging("drive-bridge");
  using namespace tribo;
  namespace msg = tribo::msg;
  try {
    const Params params = tribo::dds::load_params(common);
    if (params.run.axes != 1) throw std::invalid_argument("tribo-drive-bridge drives one axis: set run.axes=1");
    const drive::DriveScaling scaling{params.drive.counts_per_rev, params.drive.pitch_m, params.drive.gear_ratio,
                                      params.drive.rated_torque_nm};
    drive::MasterConfig mc;
    mc.node = static_cast<std::uint8_t>(params.drive.node_id);
    mc.period_s = params.rt.period_s;
    mc.abort_connection_option = params.drive.abort_connection_option;
    mc.quick_stop_option = params.drive.quick_stop_option;
    mc.max_torque_permille = params.drive.max_torque_permille;
    mc.simulated_friction = params.drive.simulated_friction == "on";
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
    const RtRequest rt{params.rt.plant_priority, params.rt.plant_cpu, true, false, params.rt.memory_lock == "all"};
    RtOutcome outcome = apply_realtime(rt);
    install_stop_handlers();

    auto transport = params.drive.transport == "socketcan" ? drive::open_socketcan(params.drive.can_interface)
                                                          : drive::open_udp(params.drive.local_port, params.drive.peer);
    drive::DriveMaster master(*transport, mc, scaling);
    master.configure();
    spdlog::info("drive node {} over {} configured: cyclic synchronous torque, abort connection option {}, quick stop "
                 "option {}, {:.4f} N per mille of rated torque", params.drive.node_id, params.drive.transport,
                 params.drive.abort_connection_option, params.drive.quick_stop_option, scaling.newton_per_permille());

    const auto machine = static_cast<std::uint32_t>(params.run.machine);
    tribo::dds::CommandInbox inbox(machine, 1);  // one drive: a machine of one axis
    tribo::dds::RequestInbox requests(1, msg::TARGET_PLANT);
    tribo::dds::Participant participant(params.run.domain_id,
                                        common.qos_file.empty() ? tribo::dds::default_qos_file() : common.qos_file,
                                        "tribo-drive-bridge", tribo::dds::security_for(common, "bridge"));
    auto* state_writer = participant.writer(tribo::dds::kMachineStateTopic, tribo::dds::kCyclicWriterProfile);
    if (mc.simulated_friction) {
      // tribo-virtual-drive's table comes from the same plant.* parameters: publish its truth for the report.
      auto* profile_writer = participant.writer(tribo::dds::kFrictionProfileTopic, tribo::dds::kLatchedWriterProfile);
      msg::FrictionProfile prof = tribo::dds::to_msg(plant_profile(params.plant, 0), 0, msg::PROFILE_TRUE, params.plant.c);
      profile_writer->write(&prof);
    }
    participant.reader(tribo::dds::kMachineCommandTopic, tribo::dds::kCommandReaderProfile, &inbox);
    participant.reader(tribo::dds::kOperatorRequestTopic, tribo::dds::kRequestReaderProfile, &requests);
    plant::CommandGuard guard(plant::GuardConfig{params.plant.force_limit_n, 3, params.plant.latch_faults == "on"});
    msg::MachineState state;
    state.machine(machine);
    state.source(msg::SOURCE_DRIVE);
    state.axes().resize(1);
    msg::AxisState& axis = state.axes()[0];
    axis.true_friction_n(std::numeric_limits<double>::quiet_NaN());
    state_writer->register_instance(&state);

    ResourceSampler resources;
    tribo::dds::FaultReporter faults([&participant](std::uint64_t id) { return participant.describe_writer(id); },
                                     &inbox.refusals(), 1, machine);
    tribo::dds::SourceTracker sources;
    std::atomic<int> drive_state{-1};
    std::atomic<std::uint64_t> silent_periods{0};
    std::atomic<bool> done{false};
    std::thread reporter([&] {  // non-RT: the drive's state changes and silences
      make_thread_normal();
      int shown = -2;
      bool silent_shown = false;
      while (!done.load()) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        const int s = drive_state.load();
        if (s != shown) {
          spdlog::info("drive: {}", s < 0 ? "statusword not a CiA 402 state" : drive::state_name(static_cast<drive::State>(s)));
        }
        shown = s;
        const bool silent = silent_periods.load() > 0;
        if (silent && !silent_shown) spdlog::warn("drive: no TPDO for {} periods: no plant state published", silent_periods.load());
        if (!silent && silent_shown) spdlog::info("drive: answering again");
        silent_shown = silent;
      }
    });

    const auto period_ns = static_cast<std::int64_t>(std::llround(params.rt.period_s * 1e9));
    const int wait_us = static_cast<int>(period_ns * 6 / 10 / 1000);
    std::int64_t tick_ns = tribo::now_ns() + 20 * period_ns;
    const std::int64_t end_ns = tick_ns + static_cast<std::int64_t>(duration_s * 1e9);
    std::uint64_t seq = 0;
    std::uint64_t ticks_late = 0;
    bool was_enabled = false;     // the drive reached operation enabled since the last operator enable
    promote_threads(rt, outcome);  // this clock thread and Fast DDS's; not the reporters and resource sampler
    tribo::dds::log_realtime_outcome(outcome, rt);
    // Under systemd: ready once the clock runs (the drive's state follows), fed while it runs.
    CycleLiveness clock;
    const tribo::dds::ServiceNotifier service(
        clock, [&clock] { return clock.beats() > 0; }, "starting the drive's clock",
        "sending SYNC every period and publishing the drive's state");
    // The cycle. RT-safe: no allocation, no locks; syscalls: clock reads, clock_nanosleep, sendto/ppoll/recvfrom,
    // the DDS write.
    while (!stop_requested() && (duration_s <= 0.0 || tick_ns < end_ns)) {
      tick_ns += period_ns;
      sleep_until_ns(tick_ns);
      clock.beat();
      // The first state published allocates its history slot inside Fast DDS: counted from the second on.
      std::optional<CycleAllocationScope> count_allocations;
      if (seq > 0) count_allocations.emplace();
      const std::int64_t wake_latency_ns = tribo::now_ns() - tick_ns;
      if (wake_latency_ns > period_ns) {
        tick_ns += (wake_latency_ns / period_ns) * period_ns;
        ++ticks_late;
      }
      if (requests.disable.exchange(0, std::memory_order_relaxed) & 1) guard.hold();
      if (requests.enable.exchange(0, std::memory_order_relaxed) & 1) {
        guard.clear_fault(seq);
        was_enabled = false;
      }
      plant::CommandEvent ev;
      while (inbox.queue().peek(ev) && ev.arrival_ns <= tick_ns) {
        guard.command(ev, seq);
        inbox.queue().drop_front();
      }
      const bool enable = !guard.latched();
      const drive::DriveSample s = master.cycle(guard.force_n(), enable, wait_us);
      drive_state.store(s.state_known ? static_cast<int>(s.state) : -1, std::memory_order_relaxed);
      if (!s.fresh) {
        silent_periods.fetch_add(1, std::memory_order_relaxed);
        continue;  // nothing to publish: the controller's watchdog notices a silent drive
      }
      silent_periods.store(0, std::memory_order_relaxed);
      const bool operating = s.state_known && s.state == drive::State::operation_enabled;
      if (operating) was_enabled = true;
      // It left operation enabled on its own (fault, quick stop): zero torque, latched until an operator enable.
      if (was_enabled && !operating && enable) guard.latch(plant::kFaultDrive);
      guard.on_sample(seq);
      std::uint32_t flags = guard.fault_flags();
      if (!operating) flags |= plant::kFaultDrive;
      state.seq(seq);
      state.sample_time_ns(tick_ns);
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
      state.commands_refused(inbox.refusals().total());
      state.wake_latency_ns(wake_latency_ns);
      state.ticks_late(ticks_late);
      state.cpu_time_ms(resources.cpu_time_ms());
      state.rss_kib(resources.rss_kib());
      state.minor_faults(resources.minor_faults());
      sources.update(faults, 0, guard.command_source(), seq);
      const std::int64_t publish_ns = tribo::now_ns();
      state.publish_time_ns(publish_ns);
      guard.note_published(seq, publish_ns);
      state_writer->write(&state);
      faults.flags.store(flags, std::memory_order_relaxed);
      ++seq;
    }
    // Leave the drive safe: disable voltage.
    master.cycle(0.0, false, wait_us);
    demote_threads();  // the teardown runs below the loops still running on this CPU
    done.store(true);
    reporter.join();
    spdlog::info("stopped after {} states; {} late wake-ups; drive: {} late frames dropped, {} unexpected frames, {} "
                 "malformed datagrams, {} EMCY (last 0x{:04X}); {} heap allocations inside cycles", seq, ticks_late,
                 master.late_frames(), master.unexpected_frames(), transport->malformed(), master.emergencies(),
                 master.last_emergency_code(), tribo::cycle_allocations());
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 0;
}
