#pragma once
// The plant's clock, as every plant server keeps it (tribo-plant-sim, tribo-drive-bridge): idl/tribo.idl's
// PlantClock rule in one place. Realtime: a tick every period of wall time. Lockstep: the next tick only when the
// command answering the last state has come (on every axis), or after plant.lockstep_timeout_s of wall time,
// which then counts as a period without a command; a command takes effect at its state's sample time plus
// plant.lockstep_delay_s of model time; plant.lockstep_pace = on keeps the ticks no faster than the period.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>

#include "tribo.h"
#include "tribo/adapters/plant_node.hpp"
#include "tribo/common/rt.hpp"
#include "tribo/common/signals.hpp"
#include "tribo/common/time.hpp"
#include "tribo/plant/params.hpp"

namespace tribo::dds {

class PlantClock {
 public:
  // Setup. The plant section's clock, a tick of period_s (rt.period_s); t0_ns: the plant time of state 0.
  PlantClock(const plant::PlantParams& p, double period_s, std::int64_t t0_ns)
      : lockstep_(p.clock == plant::ClockMode::lockstep),
        paced_(lockstep_ && p.lockstep_pace == param::OnOff::on),
        t0_ns_(t0_ns),
        period_ns_(s_to_ns(period_s)),
        timeout_ns_(s_to_ns(p.lockstep_timeout_s)),
        delay_ns_(s_to_ns(p.lockstep_delay_s)) {}

  bool lockstep() const noexcept { return lockstep_; }
  std::int64_t period_ns() const noexcept { return period_ns_; }
  std::int64_t t0_ns() const noexcept { return t0_ns_; }  // the plant time of state 0
  // The longest wall time a tick may last: the period (realtime) or the lockstep timeout.
  std::int64_t tick_timeout_ns() const noexcept { return lockstep_ ? timeout_ns_ : period_ns_; }
  // What MachineState says of the clock (clock, tick_timeout_ns). RT-safe.
  void describe(msg::MachineState& state) const noexcept {
    state.clock(lockstep_ ? msg::PLANT_CLOCK_LOCKSTEP : msg::PLANT_CLOCK_REALTIME);
    state.tick_timeout_ns(tick_timeout_ns());
  }
  // For the start-up log.
  std::string name(double timeout_s) const {
    if (!lockstep_) return "realtime";
    return "lockstep (a tick waits up to " + std::to_string(timeout_s) + " s for its command" +
           (paced_ ? ", paced at the period)" : ")");
  }
  // Setup. Lockstep: the inbox wakes the clock on every command, and this waits (at most `limit_s`, or until a
  // stop) until a command writer and a state reader have matched, so that state 0 is not lost to discovery (the
  // state topic is best effort): a lockstep plant's time waits for its loop anyway. Then the wall time the run
  // starts (pacing, ticks per second). Realtime: only that.
  void start(fdds::DataWriter* states, fdds::DataReader* commands, CommandInbox& inbox,
             double limit_s = 5.0) noexcept {
    if (lockstep_) inbox.wake_on_arrival();
    const std::int64_t give_up_ns = now_ns() + s_to_ns(limit_s);
    fdds::PublicationMatchedStatus readers;
    fdds::SubscriptionMatchedStatus writers;
    while (lockstep_ && now_ns() < give_up_ns && !stop_requested()) {
      states->get_publication_matched_status(readers);
      commands->get_subscription_matched_status(writers);
      if (readers.current_count > 0 && writers.current_count > 0) break;
      sleep_until_ns(now_ns() + 1'000'000);
    }
    wall_t0_ns_ = now_ns();
  }

  // RT-safe. Lockstep: the model time at which a command answering state `answers_seq` acts.
  std::int64_t command_time_ns(std::uint64_t answers_seq) const noexcept {
    return t0_ns_ + static_cast<std::int64_t>(answers_seq) * period_ns_ + delay_ns_;
  }

  // RT-safe (no allocation, no lock; it blocks on purpose: lockstep's wait). Lockstep: hands every command that
  // comes to apply(ev), its arrival set to its model time, until the one answering state `seq` on the last of
  // `axes` axes is among them or the timeout passed (counted). Sleeps on the inbox's semaphore between arrivals (it
  // polled every 20 us before, and at the plant's SCHED_FIFO priority that starved the normal threads on its CPU).
  template <typename Apply>
  void wait_for_answer(CommandInbox& inbox, std::uint64_t seq, unsigned axes, Apply&& apply) noexcept {
    const std::int64_t give_up_ns = now_ns() + timeout_ns_;
    for (;;) {
      guard::CommandEvent ev;
      bool answered = false;
      while (inbox.queue().pop(ev)) {
        ev.arrival_ns = command_time_ns(ev.answers_seq);
        apply(ev);
        answered |= ev.answers_seq == seq && ev.axis + 1 == axes;
      }
      if (answered) return;
      const std::int64_t now = now_ns();
      if (now >= give_up_ns || stop_requested()) {
        ++timeouts_;
        return;
      }
      inbox.wait_for_arrival(give_up_ns);
    }
  }
  // RT-safe. Lockstep: the commands that came since (late answers, another writer's), applied as wait_for_answer does.
  template <typename Apply>
  void drain(CommandInbox& inbox, Apply&& apply) noexcept {
    guard::CommandEvent ev;
    while (inbox.queue().pop(ev)) {
      ev.arrival_ns = command_time_ns(ev.answers_seq);
      apply(ev);
    }
  }
  // RT-safe. Lockstep and paced: no faster than the period.
  void pace(std::int64_t tick_ns) const noexcept {
    if (paced_) sleep_until_ns(wall_t0_ns_ + (tick_ns - t0_ns_));
  }

  std::uint64_t timeouts() const noexcept { return timeouts_; }
  double wall_s() const noexcept { return ns_to_s(now_ns() - wall_t0_ns_); }

 private:
  bool lockstep_, paced_;
  std::int64_t t0_ns_, period_ns_, timeout_ns_, delay_ns_;
  std::int64_t wall_t0_ns_ = 0;
  std::uint64_t timeouts_ = 0;
};

}  // namespace tribo::dds
