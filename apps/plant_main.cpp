// tribo-plant-sim: the table model on its own clock, over DDS. The clock thread (SCHED_FIFO) samples every axis
// and publishes them in one MachineState every period (plant.clock = realtime) or as soon as the command answering
// the last state came (lockstep, idl/tribo.idl's PlantClock); commands are stamped on arrival in the Fast DDS receive thread and handed
// over through a lock-free queue, then take effect at their arrival instant in model time.
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include <atomic>
#include <cmath>
#include <string>
#include <thread>
#include <vector>

#include "process.hpp"
#include "tribo/adapters/lockstep.hpp"
#include "tribo/adapters/plant_node.hpp"
#include "tribo/common/alloc_counter.hpp"
#include "tribo/common/liveness.hpp"
#include "tribo/common/resources.hpp"
#include "tribo/common/signals.hpp"
#include "tribo/common/spsc_queue.hpp"
#include "tribo/common/time.hpp"
#include "tribo/dds/node.hpp"
#include "tribo/dds/participant.hpp"
#include "tribo/dds/service.hpp"
#include "tribo/dds/topics.hpp"
#include "tribo/plant/config.hpp"

namespace {
namespace fdds = eprosima::fastdds::dds;
using namespace tribo;

// The emulator's fault bits are published as they are: they must be the IDL's.
static_assert(guard::kFaultCommandStale == msg::PLANT_FAULT_COMMAND_STALE && guard::kFaultCommandRejected ==
              msg::PLANT_FAULT_COMMAND_REJECTED && guard::kFaultDisabled == msg::PLANT_FAULT_DISABLED &&
              guard::kFaultLatched == msg::PLANT_FAULT_LATCHED && guard::kFaultNonFinite == msg::PLANT_FAULT_NON_FINITE &&
              guard::kFaultOutOfRange == msg::PLANT_FAULT_OUT_OF_RANGE && guard::kFaultSequence == msg::PLANT_FAULT_SEQUENCE &&
              guard::kFaultDrive == msg::PLANT_FAULT_DRIVE && guard::kFaultOverspeed == msg::PLANT_FAULT_OVERSPEED &&
              guard::kFaultStranger == msg::PLANT_FAULT_STRANGER,
              "plant/emulator.hpp and idl/tribo.idl disagree on a fault bit");

}  // namespace

int main(int argc, char** argv) {
  tribo::apps::Process process("plant-sim",
      "tribo-plant-sim: the ballscrew table emulator, its own 1 kHz clock, over DDS");
  CLI::App& app = process.app();
  const tribo::dds::CommonOptions& common = process.common();
  double duration_s = 0.0;
  app.add_option("--duration", duration_s, "stop after this many seconds (0: until SIGINT/SIGTERM)");
  return process.run(argc, argv, [&](const Params& params) {
    // SCHED_FIFO from the start: set up at SCHED_OTHER (common/rt.hpp) the plant took 0.6 s instead of 50 ms to be
    // matched by a waiting controller (three runs each; not understood yet). The teardown is demoted.
    const RtRequest rt = tribo::apps::plant_realtime(params.rt);
    RtOutcome outcome = apply_realtime(rt);

    const auto axes = static_cast<unsigned>(params.run.axes);
    const auto machine = static_cast<std::uint32_t>(params.run.machine);
    // The listeners before the participant: Fast DDS may call them until it is gone, so they must outlive it.
    tribo::dds::CommandInbox inbox(machine, axes);
    tribo::dds::RequestInbox requests(axes, msg::TARGET_PLANT);
    tribo::dds::Participant participant(params.run.domain_id,
                                        common.qos_file.empty() ? tribo::dds::default_qos_file() : common.qos_file,
                                        "tribo-plant-sim", tribo::dds::security_for(common, "plant"));
    auto* profile_writer = participant.writer(tribo::dds::kFrictionProfileTopic, tribo::dds::kLatchedWriterProfile);
    auto* state_writer = participant.writer(tribo::dds::kMachineStateTopic, tribo::dds::kCyclicWriterProfile);
    inbox.trust(participant.announced_writers());  // a plant obeys only its machine's controllers
    auto* command_reader =
        participant.reader(tribo::dds::kMachineCommandTopic, tribo::dds::kCommandReaderProfile, &inbox);
    participant.reader(tribo::dds::kOperatorRequestTopic, tribo::dds::kRequestReaderProfile, &requests);
    const std::int64_t period_ns = s_to_ns(params.rt.period_s);
    const std::int64_t t0_ns = tribo::now_ns() + 20 * period_ns;
    std::vector<plant::PlantEmulator> emus;  // one table per axis, sized once here
    emus.reserve(axes);
    msg::MachineState state;  // every axis of a tick, one sample: sized once here
    state.machine(machine);
    state.source(msg::SOURCE_SIM);
    tribo::dds::PlantClock plant_clock(params.plant, params.rt.period_s, t0_ns);
    const bool lockstep = plant_clock.lockstep();
    plant_clock.describe(state);
    state.axes().resize(axes);
    for (unsigned a = 0; a < axes; ++a) {
      const ProfileSet truth = plant_profile(params.plant, a);
      emus.emplace_back(plant::emulator_config_from(params.plant, params.rt.period_s, a), truth, params.plant.initial_position_m, t0_ns);
      msg::FrictionProfile prof = tribo::dds::to_msg(truth, a, msg::PROFILE_TRUE, params.plant.c);
      profile_writer->write(&prof);
    }
    state_writer->register_instance(&state);
    const FrictionProfile& p0 = emus.front().table().profile().forward;
    spdlog::info("{} axes; table: m {} kg, c {}, profile '{}' ({} segments over {} m), period {} ms; {} clock", axes,
                 params.plant.mass_kg, params.plant.c, params.plant.profile, p0.values_n().size(), p0.period_m(),
                 params.rt.period_s * 1e3, plant_clock.name(params.plant.lockstep_timeout_s));
    std::uint64_t skipped_ticks = 0;
    const std::int64_t end_ns = t0_ns + static_cast<std::int64_t>(duration_s * 1e9);
    std::int64_t tick_ns = t0_ns;
    ResourceSampler resources;
    tribo::dds::FaultReporter faults([&participant](std::uint64_t id) { return participant.describe_writer(id); },
                                     &inbox.refusals(), axes, machine);
    tribo::dds::SourceTracker sources;
    std::int64_t wake_latency_ns = 0;
    std::uint64_t ticks_late = 0;
    // RT-safe. Samples every axis at tick_ns and publishes them in one MachineState.
    std::uint32_t all_flags = 0;
    auto publish = [&](std::int64_t at_ns) {
      all_flags = 0;
      for (unsigned a = 0; a < axes; ++a) {
        const plant::PlantSample s = emus[a].sample(at_ns);
        msg::AxisState& out = state.axes()[a];
        if (a == 0) {
          state.seq(s.seq);  // every axis is sampled once per tick, so all count alike
          state.sample_time_ns(s.sample_time_ns);
        }
        out.position_m(s.position_m);
        out.velocity_mps(s.velocity_mps);
        out.applied_force_n(s.applied_force_n);
        out.true_friction_n(s.true_friction_n);
        out.fault_flags(s.fault_flags);
        out.answered_seq(s.answered_seq);
        out.command_latency_ns(s.command_latency_ns);
        out.commands_missed(s.commands_missed);
        out.commands_rejected(s.commands_rejected);
        out.command_source(emus[a].command_source());
        sources.update(faults, a, emus[a].command_source(), s.seq);
        all_flags |= s.fault_flags;
      }
      state.wake_latency_ns(wake_latency_ns);
      state.ticks_late(ticks_late);
      state.cpu_time_ms(resources.cpu_time_ms());
      state.rss_kib(resources.rss_kib());
      state.minor_faults(resources.minor_faults());
      state.commands_refused(inbox.refusals().total());
      const std::int64_t publish_ns = tribo::now_ns();
      state.publish_time_ns(publish_ns);
      // The command latency is counted on the plant's clock: wall time in realtime, the modelled delay in lockstep.
      for (auto& emu : emus) emu.note_published(state.seq(), lockstep ? at_ns : publish_ns);
      state_writer->write(&state);
    };
    // Publish the first sample before the cycle starts: the first write of an instance allocates its history slot
    // inside Fast DDS. In lockstep, once a controller and a reader of the states are there.
    plant_clock.start(state_writer, command_reader, inbox);
    sleep_until_ns(tick_ns);
    publish(tick_ns);
    promote_threads(rt, outcome);  // this clock thread and Fast DDS's; not the fault reporter and resource sampler
    tribo::dds::log_realtime_outcome(outcome, rt);
    // Under systemd: ready once the clock runs (the plant serves; it waits for no one), fed while it runs.
    CycleLiveness clock;
    const tribo::dds::ServiceNotifier service(
        clock, [&clock] { return clock.beats() > 0; }, "starting the table's clock",
        "publishing the table's state every period");
    // Lockstep (adapters/lockstep.hpp): a command acts at its state's sample time plus the modelled delay. RT-safe.
    auto apply_lockstep = [&](const guard::CommandEvent& ev) { emus[ev.axis].command(ev); };
    // The cycle. RT-safe: no allocation, no locks; syscalls: clock reads, clock_nanosleep, the DDS write.
    while (!stop_requested() && (duration_s <= 0.0 || tick_ns < end_ns)) {
      if (lockstep) {
        plant_clock.wait_for_answer(inbox, state.seq(), axes, apply_lockstep);
        tick_ns += period_ns;
        plant_clock.pace(tick_ns);
      } else {
        tick_ns += period_ns;
        sleep_until_ns(tick_ns);
      }
      const CycleAllocationScope count_allocations;
      clock.beat();
      const std::int64_t woke_ns = tribo::now_ns();
      wake_latency_ns = lockstep ? 0 : woke_ns - tick_ns;
      if (wake_latency_ns > period_ns) {
        // Overran by more than a period: sample now at the latest tick, counting the ticks skipped.
        const std::int64_t behind = wake_latency_ns / period_ns;
        skipped_ticks += static_cast<std::uint64_t>(behind);
        tick_ns += behind * period_ns;
        ++ticks_late;
        // A stall past the watchdog (every axis was sampled at the same instant): the commands that came before it
        // ran out take effect, then the force is zero from that instant (PlantEmulator::expire_watchdog).
        const std::int64_t cut_ns = emus.front().watchdog_end_ns();
        if (cut_ns < tick_ns) {
          guard::CommandEvent ev;
          while (inbox.queue().peek(ev) && ev.arrival_ns <= cut_ns) {
            emus[ev.axis].command(ev);
            inbox.queue().drop_front();
          }
          for (auto& emu : emus) emu.expire_watchdog();
        }
      }
      const std::uint64_t disable = requests.disable.exchange(0, std::memory_order_relaxed);
      const std::uint64_t enable = requests.enable.exchange(0, std::memory_order_relaxed);
      for (unsigned a = 0; a < axes && (disable | enable) != 0; ++a) {
        if (disable & (1ULL << a)) emus[a].hold(tick_ns - period_ns);
        if (enable & (1ULL << a)) emus[a].clear_fault(tick_ns - period_ns);
      }
      guard::CommandEvent ev;
      while (!lockstep && inbox.queue().peek(ev) && ev.arrival_ns <= tick_ns) {
        emus[ev.axis].command(ev);
        inbox.queue().drop_front();
      }
      if (lockstep) plant_clock.drain(inbox, apply_lockstep);  // late answers, or another writer's
      publish(tick_ns);
      faults.flags.store(all_flags, std::memory_order_relaxed);
      faults.note_guards(emus, [](const plant::PlantEmulator& e) -> const guard::CommandGuard& { return e.guard(); });
    }
    demote_threads();  // the teardown runs below the loops still running on this CPU
    if (lockstep) {
      const double wall_s = plant_clock.wall_s();
      spdlog::info("stopped at x = {:.6f} m after {} lockstep ticks ({} s of plant time) in {:.3f} s of wall time "
                   "({:.0f} ticks/s), {} of them without their command within {} s; {} command queue overflows; {} "
                   "heap allocations inside cycles", emus.front().table().position_m(), state.seq(),
                   ns_to_s(tick_ns - t0_ns), wall_s, static_cast<double>(state.seq()) / wall_s,
                   plant_clock.timeouts(), params.plant.lockstep_timeout_s, inbox.overflow(),
                   tribo::cycle_allocations());
    } else {
      spdlog::info("stopped at x = {:.6f} m; {} late wake-ups, {} ticks skipped, {} command queue overflows; {} heap "
                   "allocations inside cycles", emus.front().table().position_m(), ticks_late, skipped_ticks,
                   inbox.overflow(), tribo::cycle_allocations());
    }
    return 0;
  });
}
