// tribo-plant-sim: the table model on its own clock, over DDS: one emulator per axis behind the plant server
// (adapters/plant_server.hpp: the clock thread at SCHED_FIFO samples every axis and publishes them in one
// MachineState every period, plant.clock = realtime, or as soon as the command answering the last state came,
// lockstep). Commands are stamped on arrival in the Fast DDS receive thread and handed over through a lock-free
// queue, then take effect at their arrival instant in model time.
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include <string>
#include <vector>

#include "process.hpp"
#include "tribo/adapters/plant_server.hpp"
#include "tribo/common/alloc_counter.hpp"
#include "tribo/common/time.hpp"
#include "tribo/dds/node.hpp"
#include "tribo/dds/participant.hpp"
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

// The plant server's backend: one table emulator per axis, each with its command guard.
class Tables {
 public:
  Tables(const Params& params, std::int64_t t0_ns) : period_ns_(s_to_ns(params.rt.period_s)) {
    const auto axes = static_cast<unsigned>(params.run.axes);
    emus_.reserve(axes);  // sized once here
    for (unsigned a = 0; a < axes; ++a) {
      emus_.emplace_back(plant::emulator_config_from(params.plant, params.rt.period_s, a), plant_profile(params.plant, a),
                         params.plant.initial_position_m, t0_ns);
    }
  }

  // RT-safe, all (adapters/plant_server.hpp says when each runs).
  void command(const guard::CommandEvent& ev, std::uint64_t) noexcept { emus_[ev.axis].command(ev); }
  void hold(unsigned axis, std::int64_t tick_ns, std::uint64_t) noexcept { emus_[axis].hold(tick_ns - period_ns_); }
  void clear(unsigned axis, std::int64_t tick_ns, std::uint64_t) noexcept {
    emus_[axis].clear_fault(tick_ns - period_ns_);
  }
  // A stall past the watchdog (every axis was sampled at the same instant): the commands that came before it ran
  // out take effect, then the force is zero from that instant (PlantEmulator::expire_watchdog).
  void overrun(std::int64_t tick_ns, tribo::dds::CommandInbox& inbox) noexcept {
    const std::int64_t cut_ns = emus_.front().watchdog_end_ns();
    if (cut_ns >= tick_ns) return;
    guard::CommandEvent ev;
    while (inbox.queue().peek(ev) && ev.arrival_ns <= cut_ns) {
      emus_[ev.axis].command(ev);
      inbox.queue().drop_front();
    }
    for (auto& emu : emus_) emu.expire_watchdog();
  }
  bool sample(std::int64_t tick_ns, std::uint64_t, tribo::dds::AxisReport* out) noexcept {
    for (std::size_t a = 0; a < emus_.size(); ++a) {
      const plant::PlantSample s = emus_[a].sample(tick_ns);  // its seq is the server's: one sample a state
      out[a] = tribo::dds::AxisReport{s.position_m, s.velocity_mps, s.applied_force_n, s.true_friction_n,
                                      s.fault_flags, s.answered_seq, s.command_latency_ns, s.commands_missed,
                                      s.commands_rejected, emus_[a].command_source()};
      out[a].true_position_m = s.true_position_m;
    }
    return true;
  }
  void note_published(std::uint64_t seq, std::int64_t at_ns) noexcept {
    for (auto& emu : emus_) emu.note_published(seq, at_ns);
  }
  const guard::CommandGuard& guard(unsigned axis) const noexcept { return emus_[axis].guard(); }
  const plant::PlantEmulator& front() const noexcept { return emus_.front(); }

 private:
  std::int64_t period_ns_;
  std::vector<plant::PlantEmulator> emus_;
};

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
    tribo::dds::RequestInbox requests(machine, axes, msg::TARGET_PLANT);
    tribo::dds::Participant participant(params.run.domain_id, params.run.network,
                                        common.qos_file.empty() ? tribo::dds::default_qos_file() : common.qos_file,
                                        "tribo-plant-sim", tribo::dds::security_for(common, "plant"));
    auto* profile_writer = participant.writer(tribo::dds::kFrictionProfileTopic, tribo::dds::kLatchedWriterProfile);
    auto* state_writer = participant.writer(tribo::dds::kMachineStateTopic, tribo::dds::kCyclicWriterProfile);
    inbox.trust(participant.announced_writers());  // a plant obeys only its machine's controllers
    auto* command_reader =
        participant.reader(machine, tribo::dds::kMachineCommandTopic, tribo::dds::kCommandReaderProfile, &inbox);
    participant.reader(tribo::dds::kOperatorRequestTopic, tribo::dds::kRequestReaderProfile, &requests);
    const std::int64_t t0_ns =
        tribo::first_tick_ns(tribo::now_ns(), s_to_ns(params.rt.period_s), params.rt.plant_phase, 20);
    Tables tables(params, t0_ns);
    for (unsigned a = 0; a < axes; ++a) {
      msg::FrictionProfile prof = tribo::dds::to_msg(plant_profile(params.plant, a), machine, a, msg::PROFILE_TRUE,
                                                       params.plant.c);
      profile_writer->write(&prof);
    }
    tribo::dds::PlantClock plant_clock(params.plant, params.rt.period_s, t0_ns);
    const FrictionProfile& p0 = tables.front().table().profile().forward;
    spdlog::info("{} axes; table: m {} kg, c {}, profile '{}' ({} segments over {} m), period {} ms; {} clock", axes,
                 params.plant.mass_kg, params.plant.c, params.plant.profile, p0.values_n().size(), p0.period_m(),
                 params.rt.period_s * 1e3, plant_clock.name(params.plant.lockstep_timeout_s));
    tribo::dds::FaultReporter faults([&participant](std::uint64_t id) { return participant.describe_writer(id); },
                                     &inbox.refusals(), axes, machine);
    tribo::dds::PlantServer<Tables> server(tables, {inbox, requests, state_writer, command_reader, faults},
                                           plant_clock, machine, axes, msg::SOURCE_SIM, duration_s);
    // Under systemd: ready once the clock runs (the plant serves; it waits for no one), fed while it runs.
    server.run(rt, outcome, "starting the table's clock", "publishing the table's state every period");
    if (plant_clock.lockstep()) {
      const double wall_s = plant_clock.wall_s();
      spdlog::info("stopped at x = {:.6f} m after {} lockstep ticks ({} s of plant time) in {:.3f} s of wall time "
                   "({:.0f} ticks/s), {} of them without their command within {} s; {} command queue overflows; {} "
                   "heap allocations inside cycles", tables.front().table().position_m(), server.ticks(),
                   ns_to_s(server.plant_time_ns()), wall_s, static_cast<double>(server.ticks()) / wall_s,
                   plant_clock.timeouts(), params.plant.lockstep_timeout_s, inbox.overflow(),
                   tribo::cycle_allocations());
    } else {
      spdlog::info("stopped at x = {:.6f} m; {} late wake-ups, {} ticks skipped, {} command queue overflows; {} heap "
                   "allocations inside cycles", tables.front().table().position_m(), server.ticks_late(),
                   server.ticks_skipped(), inbox.overflow(), tribo::cycle_allocations());
    }
    return 0;
  });
}
