#include "tribo/common/alloc_counter.hpp"

#include <atomic>
#include <cstdlib>
#include <new>

namespace tribo {
namespace {
thread_local bool t_in_cycle = false;
std::atomic<std::uint64_t> g_cycle_allocations{0};
}  // namespace

CycleAllocationScope::CycleAllocationScope() noexcept { t_in_cycle = true; }
CycleAllocationScope::~CycleAllocationScope() { t_in_cycle = false; }
std::uint64_t cycle_allocations() noexcept { return g_cycle_allocations.load(std::memory_order_relaxed); }

}  // namespace tribo

namespace {
void* counted_alloc(std::size_t n) {
  if (tribo::t_in_cycle) tribo::g_cycle_allocations.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(n ? n : 1);
}
}  // namespace

// The replaced allocation functions pair with free(): the memory comes from malloc.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t n) {
  if (void* p = counted_alloc(n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return counted_alloc(n); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return counted_alloc(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
