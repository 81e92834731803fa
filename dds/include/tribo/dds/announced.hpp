#pragma once
// Which command writers are a tribo controller of which machine, as they announce themselves: a controller's
// MachineCommand writer carries "tribo-controller machine=M" in its user_data (DDS's USER_DATA QoS, sent with the
// writer's discovery), the active one and a hot standby alike. A plant obeys a new writer only if it announced itself
// for the plant's machine (WriterTrust, common/vocabulary.hpp; the plant's command guard acts on it); any other writer is a stranger, refused and
// latched out. Without DDS-Security an announcement can be forged: it keeps out strangers and misconfigured programs,
// not an attacker (docs/safety.md).
//
// Filled by Fast DDS's discovery thread (Participant), read by the plant's command inbox in the receive thread:
// lock-free, a fixed table of kSlots writers.
#include <array>
#include <atomic>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>

#include "tribo/common/vocabulary.hpp"

namespace tribo::dds {

// The announcement of a controller of `machine`, for its command writer's user_data.
inline std::string controller_announcement(std::uint32_t machine) {
  return "tribo-controller machine=" + std::to_string(machine);
}

// The machine a user_data announces, or -1 if it is no controller's announcement.
inline std::int64_t announced_machine(const std::string& user_data) {
  static constexpr const char* kPrefix = "tribo-controller machine=";
  const std::size_t n = std::strlen(kPrefix);
  if (user_data.compare(0, n, kPrefix) != 0 || user_data.size() == n || user_data.size() > n + 10) return -1;
  for (std::size_t i = n; i < user_data.size(); ++i) {
    if (user_data[i] < '0' || user_data[i] > '9') return -1;
  }
  const unsigned long long m = std::strtoull(user_data.c_str() + n, nullptr, 10);
  return m > 0xFFFFFFFFull ? -1 : static_cast<std::int64_t>(m);
}

class AnnouncedWriters {
 public:
  static constexpr std::size_t kSlots = 256;

  // Non-RT (discovery): writer `id` (writer_id()) announced `machine` (-1: nothing, or not a controller's). The slot
  // of a writer that left is used again, so restarted controllers never fill the table; a table full of live
  // writers keeps what it has: a writer it cannot hold stays unknown, and a plant never obeys an unknown writer.
  void note(std::uint64_t id, std::int64_t machine) noexcept {
    if (id == 0) return;
    for (Slot& s : slots_) {
      std::uint64_t expected = 0;
      if (s.id.load(std::memory_order_acquire) == id ||
          s.id.compare_exchange_strong(expected, id, std::memory_order_acq_rel)) {
        s.machine.store(machine, std::memory_order_release);
        return;
      }
    }
    for (Slot& s : slots_) {
      if (s.machine.load(std::memory_order_acquire) != kGone) continue;
      std::uint64_t gone = s.id.load(std::memory_order_acquire);
      if (s.id.compare_exchange_strong(gone, id, std::memory_order_acq_rel)) {
        s.machine.store(machine, std::memory_order_release);
        return;
      }
    }
  }

  // Non-RT (discovery): writer `id` left; its slot may be used again.
  void forget(std::uint64_t id) noexcept {
    for (Slot& s : slots_) {
      const std::uint64_t slot_id = s.id.load(std::memory_order_acquire);
      if (slot_id == 0) return;
      if (slot_id == id) s.machine.store(kGone, std::memory_order_release);
    }
  }

  // RT-safe: a scan of kSlots atomics. What writer `id` is to a plant of `machine`.
  WriterTrust trust(std::uint64_t id, std::uint32_t machine) const noexcept {
    for (const Slot& s : slots_) {
      const std::uint64_t slot_id = s.id.load(std::memory_order_acquire);
      if (slot_id == 0) break;  // slots are claimed in order: the rest are empty
      if (slot_id != id) continue;
      const std::int64_t m = s.machine.load(std::memory_order_acquire);
      if (m == kNotYet || m == kGone) return WriterTrust::unknown;
      return m == static_cast<std::int64_t>(machine) ? WriterTrust::controller : WriterTrust::stranger;
    }
    return WriterTrust::unknown;
  }

 private:
  static constexpr std::int64_t kNotYet = -2;  // claimed, its announcement not stored yet
  static constexpr std::int64_t kGone = -3;    // its writer left: the slot may be used again
  struct Slot {
    std::atomic<std::uint64_t> id{0};
    std::atomic<std::int64_t> machine{kNotYet};
  };
  std::array<Slot, kSlots> slots_{};
};

}  // namespace tribo::dds
