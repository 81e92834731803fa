#pragma once
// Counts heap allocations made inside the 1 kHz cycle of a running process. Linking alloc_counter.cpp into an
// executable replaces the global operator new with one that, only while a CycleAllocationScope is alive on the
// calling thread, adds one to a counter (a thread-local test and a relaxed atomic add: cheap enough to leave
// on). The controller and the plant publish the count, and the integration test expects zero.
#include <cstdint>

namespace tribo {

class CycleAllocationScope {
 public:
  CycleAllocationScope() noexcept;
  ~CycleAllocationScope();
  CycleAllocationScope(const CycleAllocationScope&) = delete;
  CycleAllocationScope& operator=(const CycleAllocationScope&) = delete;
};

// Allocations counted so far inside scopes, all threads.
std::uint64_t cycle_allocations() noexcept;

}  // namespace tribo
