#pragma once
// The plant's server loop, once for every plant process (tribo-plant-sim over its table emulators,
// tribo-drive-bridge over the drives on their bus): the clock master (PlantClock: realtime, a tick a period, late
// ticks skipped and counted; or lockstep), the operator's requests, the command inbox, the state fill and publish,
// the fault reporting and the liveness beat. The backend is the tables and is a template parameter, so the cycle
// makes no virtual call. A backend provides, each RT-safe:
//
//   void command(const guard::CommandEvent& ev, std::uint64_t next_seq);  a command, before state next_seq
//   void hold(unsigned axis, std::int64_t tick_ns, std::uint64_t next_seq);   tribo disable plant
//   void clear(unsigned axis, std::int64_t tick_ns, std::uint64_t next_seq);  tribo enable plant
//   void overrun(std::int64_t tick_ns, CommandInbox& inbox);  the clock woke more than a period late
//   bool sample(std::int64_t tick_ns, std::uint64_t seq, AxisReport* axes);  every axis sampled at tick_ns as
//        state seq; false: no whole machine this tick (nothing is published)
//   void note_published(std::uint64_t seq, std::int64_t at_ns);
//   const guard::CommandGuard& guard(unsigned axis) const;
#include <cstdint>
#include <limits>
#include <vector>

#include "tribo.h"
#include "tribo/adapters/lockstep.hpp"
#include "tribo/adapters/plant_node.hpp"
#include "tribo/common/alloc_counter.hpp"
#include "tribo/common/liveness.hpp"
#include "tribo/common/resources.hpp"
#include "tribo/common/rt.hpp"
#include "tribo/common/signals.hpp"
#include "tribo/common/time.hpp"
#include "tribo/dds/node.hpp"
#include "tribo/dds/requests.hpp"
#include "tribo/dds/service.hpp"

namespace tribo::dds {

// One axis of a plant's sample, as a backend reports it.
struct AxisReport {
  double position_m = 0.0;
  double velocity_mps = 0.0;
  double applied_force_n = 0.0;
  double true_friction_n = 0.0;        // NaN where the plant does not know it
  std::uint32_t fault_flags = 0;       // PLANT_FAULT_*
  std::uint64_t answered_seq = 0;
  std::int64_t command_latency_ns = -1;
  std::uint64_t commands_missed = 0;
  std::uint64_t commands_rejected = 0;
  std::uint64_t command_source = 0;
  double true_position_m = std::numeric_limits<double>::quiet_NaN();  // the table's own; NaN where not known
};

// What a plant server needs of its process: the DDS endpoints and the reporter, made by the main.
struct PlantEndpoints {
  CommandInbox& inbox;
  RequestInbox& requests;
  fdds::DataWriter* states;
  fdds::DataReader* commands;
  FaultReporter& faults;
};

template <class Backend>
class PlantServer {
 public:
  // Setup. state_source: SOURCE_SIM or SOURCE_DRIVE; duration_s 0: until a stop.
  PlantServer(Backend& backend, PlantEndpoints io, PlantClock& clock, std::uint32_t machine, unsigned axes,
              msg::PlantSource state_source, double duration_s)
      : backend_(backend), io_(io), clock_(clock), axes_(axes), duration_s_(duration_s), reports_(axes) {
    state_.machine(machine);
    state_.source(state_source);
    clock_.describe(state_);
    state_.axes().resize(axes);
    io_.states->register_instance(&state_);
  }

  // Serves until a stop or the duration: state 0 at the clock's t0 (its first write allocates inside Fast DDS, so
  // the threads are promoted after it), then a state a tick. Under systemd, ready once the clock runs. The
  // threads are demoted before it returns.
  void run(const RtRequest& rt, RtOutcome& outcome, const char* starting, const char* serving) {
    clock_.start(io_.states, io_.commands, io_.inbox);  // lockstep: once a controller and a state reader are there
    tick_ns_ = clock_.t0_ns();
    sleep_until_ns(tick_ns_);
    step();
    promote_threads(rt, outcome);  // this clock thread and Fast DDS's; not the reporters and resource sampler
    log_realtime_outcome(outcome, rt);
    CycleLiveness beat;
    const ServiceNotifier service(beat, [&beat] { return beat.beats() > 0; }, starting, serving);
    const std::int64_t period_ns = clock_.period_ns();
    const std::int64_t end_ns = clock_.t0_ns() + s_to_ns(duration_s_);
    auto apply = [this](const guard::CommandEvent& ev) { backend_.command(ev, seq_); };
    // The cycle. RT-safe: no allocation, no locks; syscalls: clock reads, clock_nanosleep (or the lockstep wait),
    // the backend's, the DDS write.
    while (!stop_requested() && (duration_s_ <= 0.0 || tick_ns_ < end_ns)) {
      if (clock_.lockstep()) {
        if (seq_ > 0) clock_.wait_for_answer(io_.inbox, seq_ - 1, axes_, apply);
        tick_ns_ += period_ns;
        clock_.pace(tick_ns_);
      } else {
        tick_ns_ += period_ns;
        sleep_until_ns(tick_ns_);
      }
      const CycleAllocationScope count_allocations;
      beat.beat();
      ++ticks_;
      wake_latency_ns_ = clock_.lockstep() ? 0 : now_ns() - tick_ns_;
      if (wake_latency_ns_ > period_ns) {
        // Overran by more than a period: sample now at the latest tick, counting the ticks skipped.
        const std::int64_t behind = wake_latency_ns_ / period_ns;
        ticks_skipped_ += static_cast<std::uint64_t>(behind);
        tick_ns_ += behind * period_ns;
        ++ticks_late_;
        backend_.overrun(tick_ns_, io_.inbox);
      }
      step();
    }
    demote_threads();  // the teardown runs below the loops still running on this CPU
  }

  std::uint64_t states() const noexcept { return seq_; }  // published so far
  std::uint64_t ticks() const noexcept { return ticks_; }  // after state 0's
  std::uint64_t ticks_late() const noexcept { return ticks_late_; }
  std::uint64_t ticks_skipped() const noexcept { return ticks_skipped_; }
  std::int64_t plant_time_ns() const noexcept { return tick_ns_ - clock_.t0_ns(); }

 private:
  // RT-safe. One tick: the operator's requests, the commands that came, the sample, the publish.
  void step() noexcept {
    const std::uint64_t disable = io_.requests.disable.exchange(0, std::memory_order_relaxed);
    const std::uint64_t enable = io_.requests.enable.exchange(0, std::memory_order_relaxed);
    for (unsigned a = 0; a < axes_ && (disable | enable) != 0; ++a) {
      if (disable & (1ULL << a)) backend_.hold(a, tick_ns_, seq_);
      if (enable & (1ULL << a)) backend_.clear(a, tick_ns_, seq_);
    }
    auto apply = [this](const guard::CommandEvent& ev) { backend_.command(ev, seq_); };
    if (clock_.lockstep()) {
      clock_.drain(io_.inbox, apply);  // late answers, or another writer's
    } else {
      guard::CommandEvent ev;
      while (io_.inbox.queue().peek(ev) && ev.arrival_ns <= tick_ns_) {
        apply(ev);
        io_.inbox.queue().drop_front();
      }
    }
    if (!backend_.sample(tick_ns_, seq_, reports_.data())) return;
    std::uint32_t all_flags = 0;
    for (unsigned a = 0; a < axes_; ++a) {
      const AxisReport& r = reports_[a];
      msg::AxisState& out = state_.axes()[a];
      out.position_m(r.position_m);
      out.velocity_mps(r.velocity_mps);
      out.applied_force_n(r.applied_force_n);
      out.true_friction_n(r.true_friction_n);
      out.true_position_m(r.true_position_m);
      out.fault_flags(r.fault_flags);
      out.answered_seq(r.answered_seq);
      out.command_latency_ns(r.command_latency_ns);
      out.commands_missed(r.commands_missed);
      out.commands_rejected(r.commands_rejected);
      out.command_source(r.command_source);
      sources_.update(io_.faults, a, r.command_source, seq_);
      all_flags |= r.fault_flags;
    }
    state_.seq(seq_);
    state_.sample_time_ns(tick_ns_);
    state_.wake_latency_ns(wake_latency_ns_);
    state_.ticks_late(ticks_late_);
    state_.cpu_time_ms(resources_.cpu_time_ms());
    state_.rss_kib(resources_.rss_kib());
    state_.minor_faults(resources_.minor_faults());
    state_.commands_refused(io_.inbox.refusals().total());
    const std::int64_t publish_ns = now_ns();
    state_.publish_time_ns(publish_ns);
    // The command latency is counted on the plant's clock: wall time in realtime, the modelled delay in lockstep.
    backend_.note_published(seq_, clock_.lockstep() ? tick_ns_ : publish_ns);
    io_.states->write(&state_);
    io_.faults.flags.store(all_flags, std::memory_order_relaxed);
    io_.faults.note_guards(axes_, [this](unsigned a) -> const guard::CommandGuard& { return backend_.guard(a); });
    ++seq_;
  }

  Backend& backend_;
  PlantEndpoints io_;
  PlantClock& clock_;
  const unsigned axes_;
  const double duration_s_;
  msg::MachineState state_;           // every axis of a tick, one sample: sized once here
  std::vector<AxisReport> reports_;   // sized once here
  ResourceSampler resources_;
  SourceTracker sources_;
  std::uint64_t seq_ = 0;             // the next state's
  std::int64_t tick_ns_ = 0;
  std::int64_t wake_latency_ns_ = 0;
  std::uint64_t ticks_ = 0;
  std::uint64_t ticks_late_ = 0;
  std::uint64_t ticks_skipped_ = 0;
};

}  // namespace tribo::dds
