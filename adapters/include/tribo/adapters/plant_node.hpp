#pragma once
// What every plant node shares (tribo-plant-sim, tribo-drive-bridge; their loop is plant_server.hpp): the command
// inbox (machine commands stamped on arrival in the Fast DDS receive thread and handed to the clock thread through
// a lock-free queue) and the non-RT reporter that logs each change of the fault bits; the operator requests are in
// dds/requests.hpp.
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <spdlog/spdlog.h>

#include <semaphore.h>
#include <time.h>

#include <array>
#include <atomic>
#include <functional>
#include <chrono>
#include <cstdint>
#include <string>
#include <thread>

#include "tribo.h"
#include "tribo/common/alloc_counter.hpp"
#include "tribo/common/rt.hpp"
#include "tribo/common/spsc_queue.hpp"
#include "tribo/dds/announced.hpp"
#include "tribo/dds/node.hpp"
#include "tribo/dds/requests.hpp"
#include "tribo/guard/command_guard.hpp"

namespace tribo::dds {
namespace fdds = eprosima::fastdds::dds;

// Machine commands refused whole, by reason, for the log (the inbox counts, the reporter logs).
struct CommandRefusals {
  std::atomic<std::uint64_t> other_machine{0};   // addressed to another machine
  std::atomic<std::uint32_t> last_machine{0};    // ... the last such machine id
  std::atomic<std::uint64_t> axis_count{0};      // with another number of axes than this plant has
  std::atomic<std::uint32_t> last_axis_count{0}; // ... the last such count
  std::uint64_t total() const noexcept {
    return other_machine.load(std::memory_order_relaxed) + axis_count.load(std::memory_order_relaxed);
  }
};

// The command inbox of one machine: a MachineCommand for this machine with one entry per axis becomes one
// CommandEvent per axis (same arrival, sequence and writer), which the clock thread applies together. A command
// for another machine, or with another number of axes, is refused whole and counted: the plant's watchdog then
// takes the safe action as if it never came.
class CommandInbox : public fdds::DataReaderListener {
 public:
  // announced: what each command writer announced (Participant::announced_writers()); without it every writer
  // counts as a controller of this machine (a test's inbox).
  CommandInbox(std::uint32_t machine, unsigned axes, const AnnouncedWriters* announced = nullptr)
      : machine_(machine), axes_(axes), announced_(announced) {
    command_.axes().reserve(TRIBO_MAX_AXES);  // deserializing never allocates
    sem_init(&arrived_, 0, 0);
  }
  ~CommandInbox() override { sem_destroy(&arrived_); }
  CommandInbox(const CommandInbox&) = delete;
  CommandInbox& operator=(const CommandInbox&) = delete;
  // Setup, before the reader exists: the participant is made after the inbox it listens with.
  void trust(const AnnouncedWriters& announced) { announced_ = &announced; }

  // RT: Fast DDS receive thread. RT-safe: stamps, copies into the lock-free queue; never blocks.
  void on_data_available(fdds::DataReader* reader) override {
    const CycleAllocationScope count_allocations;
    while (reader->take_next_sample(&command_, &info_) == ReturnCode_t::RETCODE_OK) {
      if (!info_.valid_data) continue;
      if (command_.machine() != machine_) {
        refusals_.last_machine.store(command_.machine(), std::memory_order_relaxed);
        refusals_.other_machine.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      if (command_.axes().size() != axes_) {
        refusals_.last_axis_count.store(static_cast<std::uint32_t>(command_.axes().size()), std::memory_order_relaxed);
        refusals_.axis_count.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      guard::CommandEvent ev;
      ev.arrival_ns = tribo::now_ns();
      ev.seq = command_.seq();
      ev.answers_seq = command_.answers_seq();
      ev.source = writer_id(info_.publication_handle);
      ev.trust = announced_ == nullptr ? WriterTrust::controller : announced_->trust(ev.source, machine_);
      for (std::uint32_t a = 0; a < axes_; ++a) {
        ev.axis = a;
        ev.force_n = command_.axes()[a].force_n();
        ev.enable = command_.axes()[a].enable();
        if (!queue_.push(ev)) overflow_.fetch_add(1, std::memory_order_relaxed);
      }
      if (wake_on_arrival_.load(std::memory_order_relaxed)) sem_post(&arrived_);
    }
  }

  // Setup: the clock thread will wait for commands (lockstep) instead of reading the queue on its own ticks.
  void wake_on_arrival() noexcept { wake_on_arrival_.store(true, std::memory_order_relaxed); }
  // RT: the clock thread, lockstep only. Blocks until a command came since the last wake-up (or one is left from
  // an earlier one: the caller re-checks the queue), the deadline on CLOCK_MONOTONIC passed, or a signal came.
  void wait_for_arrival(std::int64_t deadline_ns) noexcept {
    timespec ts{};
    ts.tv_sec = static_cast<time_t>(deadline_ns / 1'000'000'000);
    ts.tv_nsec = static_cast<long>(deadline_ns % 1'000'000'000);
    sem_clockwait(&arrived_, CLOCK_MONOTONIC, &ts);
  }

  // 64 ticks of 64 axes: the clock thread drains it every period.
  SpscQueue<guard::CommandEvent, 4096>& queue() { return queue_; }
  std::uint64_t overflow() const { return overflow_.load(std::memory_order_relaxed); }
  const CommandRefusals& refusals() const { return refusals_; }

 private:
  std::uint32_t machine_;
  unsigned axes_;
  const AnnouncedWriters* announced_;
  msg::MachineCommand command_;
  fdds::SampleInfo info_;
  SpscQueue<guard::CommandEvent, 4096> queue_;
  std::atomic<std::uint64_t> overflow_{0};
  std::atomic<bool> wake_on_arrival_{false};
  sem_t arrived_;  // posted per command once wake_on_arrival(): the lockstep clock sleeps on it
  CommandRefusals refusals_;
};

// Names the fault bits for the log.
inline std::string describe_faults(std::uint32_t f) {
  std::string out;
  auto add = [&](std::uint32_t bit, const char* what) {
    if (f & bit) out += std::string(out.empty() ? "" : ", ") + what;
  };
  add(guard::kFaultLatched, "LATCHED: zero force until cleared");
  add(guard::kFaultCommandStale, ("no fresh command for " + std::to_string(kWatchdogPeriods) + " periods").c_str());
  add(guard::kFaultNonFinite, "a command was not finite");
  add(guard::kFaultOutOfRange, "a command exceeded plant.force_limit_n");
  add(guard::kFaultSequence, "a command's sequence regressed or answered a state not yet sampled");
  add(guard::kFaultDisabled, "commands say disabled");
  add(guard::kFaultDrive, "the drive is not in operation enabled (fault, quick stop or lost): see the bridge's log");
  add(guard::kFaultOverspeed, "OVERSPEED: the table moved faster than plant.max_speed_mps");
  add(guard::kFaultStranger, "STRANGER: a writer that announced no controller of this machine sent commands (refused; "
                             "`tribo enable plant` once it is gone)");
  return out.empty() ? "none" : out;
}

// Non-RT: logs every change of the plant's fault flags (the cycle only stores them in an atomic) and every change
// of the writer whose commands an axis applies (the cycle reports it with note_source(); the reporter names the
// writers through the participant's discovery: participant name and GUID). Nothing moves the table unseen: a
// stranger writing with a higher ownership strength shows up here the period it takes over.
class FaultReporter {
 public:
  // describe: who a writer is (Participant::describe_writer), called from the reporter's thread.
  // refusals: the inbox's counts of machine commands refused whole, logged as they grow (may be null).
  explicit FaultReporter(std::function<std::string(std::uint64_t)> describe = nullptr,
                         const CommandRefusals* refusals = nullptr, unsigned axes = 0, std::uint32_t machine = 0)
      : describe_(std::move(describe)),
        refusals_(refusals),
        axes_(axes),
        machine_(machine),
        thread_([this] {
          make_thread_normal();
          std::uint32_t shown = kNever;
          while (!done_.load(std::memory_order_relaxed)) {
            std::this_thread::sleep_for(std::chrono::milliseconds(50));
            report_sources();
            report_refusals();
            report_refused_commands();
            const std::uint32_t now = flags.load(std::memory_order_relaxed);
            if (now != shown && now != kNever) {
              if (now & guard::kFaultLatched) {
                spdlog::warn("plant faults: {}", describe_faults(now));
              } else {
                spdlog::info("plant faults: {}", describe_faults(now));
              }
              shown = now;
            }
          }
          report_sources();
        }) {}
  ~FaultReporter() {
    done_.store(true, std::memory_order_relaxed);
    thread_.join();
  }
  FaultReporter(const FaultReporter&) = delete;
  FaultReporter& operator=(const FaultReporter&) = delete;

  // RT-safe (the plant's cycle, one thread): axis `axis` applied its first command of writer `now` (was `before`,
  // 0 = none) in the period that ended with state `seq`.
  void note_source(std::uint32_t axis, std::uint64_t before, std::uint64_t now, std::uint64_t seq) noexcept {
    if (!changes_.push(SourceChange{axis, before, now, seq})) lost_.fetch_add(1, std::memory_order_relaxed);
  }

  // RT-safe (the plant's cycle, once a period): the command guards' refusals, for the log: the totals over every
  // axis and the writer of the newest refused command. guard_of(a) is the CommandGuard of axis a.
  template <class GuardOf>
  void note_guards(unsigned axes, GuardOf guard_of) noexcept {
    std::uint64_t refused_total = 0, unannounced_total = 0;
    for (unsigned a = 0; a < axes; ++a) {
      const guard::CommandGuard& guard = guard_of(a);
      refused_total += guard.commands_rejected();
      unannounced_total += guard.commands_unannounced();
      if (guard.refused_source() != 0) refused_source.store(guard.refused_source(), std::memory_order_relaxed);
    }
    refused.store(refused_total, std::memory_order_relaxed);
    unannounced.store(unannounced_total, std::memory_order_relaxed);
  }

  static constexpr std::uint32_t kNever = ~0U;
  std::atomic<std::uint32_t> flags{kNever};  // OR of all axes' flags, written by the cycle
  // Through note_guards(): commands refused so far (every axis), the writer of the newest refused one, and
  // commands not applied because discovery had not described their writer yet.
  std::atomic<std::uint64_t> refused{0};
  std::atomic<std::uint64_t> refused_source{0};
  std::atomic<std::uint64_t> unannounced{0};

 private:
  struct SourceChange {
    std::uint32_t axis;
    std::uint64_t before, now, seq;
  };
  std::string name(std::uint64_t id) const {
    if (id == 0) return "none";
    return describe_ ? describe_(id) : fmt::format("writer id {:016x}", id);
  }
  // One line per change of writer: the axes of a machine change together (one command serves them all), and a
  // run of axes with the same change at the same state is named as a range.
  void report_sources() {
    SourceChange c{};
    bool have = false;
    SourceChange run{};
    std::uint32_t last_axis = 0;
    auto say = [&] {
      const std::string axes = run.axis == last_axis ? fmt::format("axis {}", run.axis)
                                                     : fmt::format("axes {}-{}", run.axis, last_axis);
      if (run.before == 0) {
        spdlog::info("{}: applying the commands of {} (from state {})", axes, name(run.now), run.seq);
      } else {
        spdlog::warn("{}: the writer whose commands move the table changed at state {}: from {} to {}", axes,
                     run.seq, name(run.before), name(run.now));
      }
    };
    while (changes_.pop(c)) {
      if (have && c.axis == last_axis + 1 && c.before == run.before && c.now == run.now && c.seq == run.seq) {
        last_axis = c.axis;
        continue;
      }
      if (have) say();
      run = c;
      last_axis = c.axis;
      have = true;
    }
    if (have) say();
    if (const std::uint64_t lost = lost_.exchange(0, std::memory_order_relaxed)) {
      spdlog::warn("{} changes of the command writer not logged: more than 256 in 50 ms", lost);
    }
  }

  // Every refused command names its sender: at most a line a second, with the count, the writer and the reasons.
  void report_refused_commands() {
    const std::int64_t now = tribo::now_ns();
    if (now - commands_shown_ns_ < 1'000'000'000) return;
    const std::uint64_t n = refused.load(std::memory_order_relaxed);
    const std::uint64_t u = unannounced.load(std::memory_order_relaxed);
    if (n != refused_shown_) {
      const std::uint32_t f = flags.load(std::memory_order_relaxed);
      spdlog::warn("{} commands refused ({} so far), the last from {}: {}", n - refused_shown_, n,
                   name(refused_source.load(std::memory_order_relaxed)), describe_faults(f == kNever ? 0 : f));
      refused_shown_ = n;
      commands_shown_ns_ = now;
    }
    if (u != unannounced_shown_) {
      spdlog::info("{} commands not applied: their writer was not yet described by discovery ({} so far)",
                   u - unannounced_shown_, u);
      unannounced_shown_ = u;
      commands_shown_ns_ = now;
    }
  }

  // At most once a second, with the counts.
  void report_refusals() {
    if (refusals_ == nullptr) return;
    const std::int64_t now = tribo::now_ns();
    if (now - refusals_shown_ns_ < 1'000'000'000) return;
    const std::uint64_t other = refusals_->other_machine.load(std::memory_order_relaxed);
    const std::uint64_t count = refusals_->axis_count.load(std::memory_order_relaxed);
    if (other != other_shown_ || count != count_shown_) refusals_shown_ns_ = now;
    if (other != other_shown_) {
      spdlog::error("{} commands for machine {} refused ({} so far): this plant is machine {} (run.machine)",
                    other - other_shown_, refusals_->last_machine.load(std::memory_order_relaxed), other, machine_);
      other_shown_ = other;
    }
    if (count != count_shown_) {
      spdlog::error("{} commands with {} axes refused ({} so far): this plant has {} axes (run.axes); no force "
                    "applied from them, the watchdog takes the safe action",
                    count - count_shown_, refusals_->last_axis_count.load(std::memory_order_relaxed), count, axes_);
      count_shown_ = count;
    }
  }

  std::function<std::string(std::uint64_t)> describe_;
  const CommandRefusals* refusals_;
  unsigned axes_;
  std::uint32_t machine_;
  std::uint64_t other_shown_ = 0, count_shown_ = 0, refused_shown_ = 0, unannounced_shown_ = 0;
  std::int64_t commands_shown_ns_ = 0;
  std::int64_t refusals_shown_ns_ = 0;
  SpscQueue<SourceChange, 256> changes_;
  std::atomic<std::uint64_t> lost_{0};
  std::atomic<bool> done_{false};
  std::thread thread_;
};

// RT-safe. Tracks the command writer of each axis (up to a machine's TRIBO_MAX_AXES) and tells the reporter when
// it changes.
class SourceTracker {
 public:
  static constexpr unsigned kMaxAxes = TRIBO_MAX_AXES;
  void update(FaultReporter& reporter, std::uint32_t axis, std::uint64_t source, std::uint64_t seq) noexcept {
    if (axis >= kMaxAxes || source == last_[axis]) return;
    reporter.note_source(axis, last_[axis], source, seq);
    last_[axis] = source;
  }

 private:
  std::array<std::uint64_t, kMaxAxes> last_{};
};

}  // namespace tribo::dds
