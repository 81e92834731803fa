#pragma once
// What every plant node shares (tribo-plant-sim, tribo-drive-bridge): the command inbox (commands stamped on
// arrival in the Fast DDS receive thread and handed to the clock thread through a lock-free queue) and the non-RT
// reporter that logs each change of the fault bits; the operator requests are in requests.hpp.
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <spdlog/spdlog.h>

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
#include "tribo/dds/node.hpp"
#include "tribo/dds/requests.hpp"
#include "tribo/plant/command_guard.hpp"

namespace tribo::dds {
namespace fdds = eprosima::fastdds::dds;

class CommandInbox : public fdds::DataReaderListener {
 public:
  explicit CommandInbox(unsigned axes) : axes_(axes) {}

  // RT: Fast DDS receive thread. RT-safe: stamps, copies into the lock-free queue; never blocks.
  void on_data_available(fdds::DataReader* reader) override {
    const CycleAllocationScope count_allocations;
    while (reader->take_next_sample(&command_, &info_) == ReturnCode_t::RETCODE_OK) {
      if (!info_.valid_data || command_.axis() >= axes_) continue;
      plant::CommandEvent ev;
      ev.axis = command_.axis();
      ev.arrival_ns = tribo::now_ns();
      ev.seq = command_.seq();
      ev.answers_seq = command_.answers_seq();
      ev.force_n = command_.force_n();
      ev.enable = command_.enable();
      ev.source = writer_id(info_.publication_handle);
      if (!queue_.push(ev)) overflow_.fetch_add(1, std::memory_order_relaxed);
    }
  }

  SpscQueue<plant::CommandEvent, 1024>& queue() { return queue_; }
  std::uint64_t overflow() const { return overflow_.load(std::memory_order_relaxed); }

 private:
  unsigned axes_;
  msg::ActuatorCommand command_;
  fdds::SampleInfo info_;
  SpscQueue<plant::CommandEvent, 1024> queue_;
  std::atomic<std::uint64_t> overflow_{0};
};

// Names the fault bits for the log.
inline std::string describe_faults(std::uint32_t f) {
  std::string out;
  auto add = [&](std::uint32_t bit, const char* what) {
    if (f & bit) out += std::string(out.empty() ? "" : ", ") + what;
  };
  add(plant::kFaultLatched, "LATCHED: zero force until cleared");
  add(plant::kFaultCommandStale, ("no fresh command for " + std::to_string(kWatchdogPeriods) + " periods").c_str());
  add(plant::kFaultNonFinite, "a command was not finite");
  add(plant::kFaultOutOfRange, "a command exceeded plant.force_limit_n");
  add(plant::kFaultSequence, "a command's sequence regressed or answered a state not yet sampled");
  add(plant::kFaultDisabled, "commands say disabled");
  add(plant::kFaultDrive, "the drive is not in operation enabled (fault, quick stop or lost): see the bridge's log");
  add(plant::kFaultOverspeed, "OVERSPEED: the table moved faster than plant.max_speed_mps");
  return out.empty() ? "none" : out;
}

// Non-RT: logs every change of the plant's fault flags (the cycle only stores them in an atomic) and every change
// of the writer whose commands an axis applies (the cycle reports it with note_source(); the reporter names the
// writers through the participant's discovery: participant name and GUID). Nothing moves the table unseen: a
// stranger writing with a higher ownership strength shows up here the period it takes over.
class FaultReporter {
 public:
  // describe: who a writer is (Participant::describe_writer), called from the reporter's thread.
  explicit FaultReporter(std::function<std::string(std::uint64_t)> describe = nullptr)
      : describe_(std::move(describe)),
        thread_([this] {
          make_thread_normal();
          std::uint32_t shown = kNever;
          while (!done_.load(std::memory_order_relaxed)) {
            std::this_thread::sleep_for(std::chrono::milliseconds(50));
            report_sources();
            const std::uint32_t now = flags.load(std::memory_order_relaxed);
            if (now != shown && now != kNever) {
              if (now & plant::kFaultLatched) {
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

  static constexpr std::uint32_t kNever = ~0U;
  std::atomic<std::uint32_t> flags{kNever};  // OR of all axes' flags, written by the cycle

 private:
  struct SourceChange {
    std::uint32_t axis;
    std::uint64_t before, now, seq;
  };
  std::string name(std::uint64_t id) const {
    if (id == 0) return "none";
    return describe_ ? describe_(id) : fmt::format("writer id {:016x}", id);
  }
  void report_sources() {
    SourceChange c{};
    while (changes_.pop(c)) {
      if (c.before == 0) {
        spdlog::info("axis {}: applying the commands of {} (from state {})", c.axis, name(c.now), c.seq);
      } else {
        spdlog::warn("axis {}: the writer whose commands move the table changed at state {}: from {} to {}", c.axis,
                     c.seq, name(c.before), name(c.now));
      }
    }
    if (const std::uint64_t lost = lost_.exchange(0, std::memory_order_relaxed)) {
      spdlog::warn("{} changes of the command writer not logged: more than 64 in 50 ms", lost);
    }
  }

  std::function<std::string(std::uint64_t)> describe_;
  SpscQueue<SourceChange, 64> changes_;
  std::atomic<std::uint64_t> lost_{0};
  std::atomic<bool> done_{false};
  std::thread thread_;
};

// RT-safe. Tracks the command writer of each axis (up to kMaxAxes) and tells the reporter when it changes.
class SourceTracker {
 public:
  static constexpr unsigned kMaxAxes = 64;
  void update(FaultReporter& reporter, std::uint32_t axis, std::uint64_t source, std::uint64_t seq) noexcept {
    if (axis >= kMaxAxes || source == last_[axis]) return;
    reporter.note_source(axis, last_[axis], source, seq);
    last_[axis] = source;
  }

 private:
  std::array<std::uint64_t, kMaxAxes> last_{};
};

}  // namespace tribo::dds
