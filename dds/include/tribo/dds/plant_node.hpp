#pragma once
// What every plant node shares (tribo-plant-sim, tribo-drive-bridge): the command inbox (commands stamped on
// arrival in the Fast DDS receive thread and handed to the clock thread through a lock-free queue) and the non-RT
// reporter that logs each change of the fault bits; the operator requests are in requests.hpp.
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <spdlog/spdlog.h>

#include <atomic>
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
  add(plant::kFaultCommandStale, "no fresh command for 3 periods");
  add(plant::kFaultNonFinite, "a command was not finite");
  add(plant::kFaultOutOfRange, "a command exceeded plant.force_limit_n");
  add(plant::kFaultSequence, "a command's sequence regressed or answered a state not yet sampled");
  add(plant::kFaultDisabled, "commands say disabled");
  add(plant::kFaultDrive, "the drive is not in operation enabled (fault, quick stop or lost): see the bridge's log");
  return out.empty() ? "none" : out;
}

// Non-RT: logs every change of the plant's fault flags (the cycle only stores them in an atomic).
class FaultReporter {
 public:
  FaultReporter()
      : thread_([this] {
          make_thread_normal();
          std::uint32_t shown = kNever;
          while (!done_.load(std::memory_order_relaxed)) {
            std::this_thread::sleep_for(std::chrono::milliseconds(50));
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
        }) {}
  ~FaultReporter() {
    done_.store(true, std::memory_order_relaxed);
    thread_.join();
  }
  static constexpr std::uint32_t kNever = ~0U;
  std::atomic<std::uint32_t> flags{kNever};  // OR of all axes' flags, written by the cycle

 private:
  std::atomic<bool> done_{false};
  std::thread thread_;
};

}  // namespace tribo::dds
