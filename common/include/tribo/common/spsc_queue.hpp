#pragma once
// Bounded single-producer single-consumer queue: the hand-off between the 1 kHz cycle and the threads
// around it. Capacity is a template parameter; storage is inside the object, so nothing allocates after
// construction. Neither side ever blocks: push() on a full queue and pop() on an empty one return false.
#include <array>
#include <atomic>
#include <cstddef>
#include <type_traits>

namespace tribo {

template <typename T, std::size_t Capacity>
class SpscQueue {
  static_assert(Capacity >= 2 && (Capacity & (Capacity - 1)) == 0, "Capacity must be a power of two");
  static_assert(std::is_trivially_copyable_v<T>, "elements are copied by value across threads");

 public:
  // Producer side. RT-safe: no allocation, no locks, no syscalls.
  bool push(const T& value) noexcept {
    const std::size_t head = head_.load(std::memory_order_relaxed);  // only the producer writes head_
    // acquire: the consumer's reads of the slot we are about to overwrite happened before its tail_ store.
    if (head - tail_.load(std::memory_order_acquire) == Capacity) return false;
    slots_[head & (Capacity - 1)] = value;
    // release: the slot's contents are visible before the consumer sees the new head_.
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  // Producer side: how many pushes would succeed now (at least; the consumer may free more). RT-safe.
  std::size_t free_slots() const noexcept {
    return Capacity - (head_.load(std::memory_order_relaxed) - tail_.load(std::memory_order_acquire));
  }

  // Consumer side. RT-safe.
  bool pop(T& out) noexcept {
    if (!peek(out)) return false;
    drop_front();
    return true;
  }

  // Consumer side: copies the oldest element without removing it. RT-safe.
  bool peek(T& out) const noexcept {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);  // only the consumer writes tail_
    // acquire: pairs with the producer's release store of head_, so the slot is fully written.
    if (tail == head_.load(std::memory_order_acquire)) return false;
    out = slots_[tail & (Capacity - 1)];
    return true;
  }

  // Consumer side: removes the oldest element (call only after a successful peek). RT-safe.
  void drop_front() noexcept {
    // release: our read of the slot completes before the producer may reuse it.
    tail_.store(tail_.load(std::memory_order_relaxed) + 1, std::memory_order_release);
  }

  static constexpr std::size_t capacity() noexcept { return Capacity; }

 private:
  // Separate cache lines so producer and consumer do not false-share their indices.
  alignas(64) std::atomic<std::size_t> head_{0};
  alignas(64) std::atomic<std::size_t> tail_{0};
  alignas(64) std::array<T, Capacity> slots_{};
};

}  // namespace tribo
