// The 1 kHz cycle must not allocate. This binary replaces the global allocation functions with counting ones
// and runs the offline twin's loop (the controller's sessions and the plant emulator) through the paper's experiment.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "tribo/params/params.hpp"
#include "tribo/sim/offline.hpp"

namespace {
std::atomic<long> g_allocations{0};
std::atomic<bool> g_counting{false};
}  // namespace

void* operator new(std::size_t n) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
// GCC warns about free() on memory from the replaced operator new, which is malloc here: that is the point.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

using namespace tribo;

namespace {
// The paper's experiment, 20 s, as tribo-sim runs it (sim/offline.hpp): the plant emulator on a virtual clock and
// the controller's session, the command 50 us after each sample. Counts the allocations of the loop alone.
long allocations_of_the_papers_experiment(const Params& p) {
  sim::OfflineLoop loop(p, plant_profile(p.plant), controller_profile(p), 50e-6);
  g_allocations = 0;
  g_counting = true;
  const std::uint64_t cycles = loop.run([](const monitor::RecordRow&, const control::AxisController&) {});
  g_counting = false;
  // 20 s driven, after the session's start-up (the supervisor's consistent samples at rest).
  EXPECT_EQ(cycles, 20000u + static_cast<std::uint64_t>(p.controller.supervisor.consistent_samples - 1));
  return g_allocations.load();
}
}  // namespace

TEST(CycleAllocations, ControlCycleAndPlantTickAllocateNothingOverThePapersExperiment) {
  // Sanity check that the counter works at all.
  g_allocations = 0;
  g_counting = true;
  auto* probe = new int(3);
  g_counting = false;
  delete probe;
  ASSERT_EQ(g_allocations.exchange(0), 1);
  for (Scheme scheme : {Scheme::none, Scheme::constant, Scheme::position, Scheme::asymmetric}) {
    Params p;
    p.controller.axis.scheme = scheme;
    EXPECT_EQ(allocations_of_the_papers_experiment(p), 0) << "scheme " << scheme_name(scheme);
  }
}

TEST(CycleAllocations, TheObserversBeyondThePaperAllocateNothingInTheCycleEither) {
  Params p;
  p.controller.axis.estimator.observer.update = control::ObserverUpdate::exact;
  p.controller.axis.estimator.input = control::ObserverInput::applied;
  p.controller.axis.lookup.predict_s = 0.0005;
  p.controller.axis.standstill.mode = control::StandstillMode::breakaway;
  p.controller.axis.standstill.speed_mps = 0.01;
  p.controller.axis.estimator.phase_candidates = 64;
  p.controller.axis.compensation.learn_bins = 100;
  p.controller.axis.presliding.fade_m = 1e-4;
  p.controller.axis.presliding.adapt_after_m = 1e-4;
  EXPECT_EQ(allocations_of_the_papers_experiment(p), 0);
  p.controller.axis.presliding.bristle_m = 1e-4;
  EXPECT_EQ(allocations_of_the_papers_experiment(p), 0);
}
