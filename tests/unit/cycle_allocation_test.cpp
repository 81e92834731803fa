// The 1 kHz cycle must not allocate. This binary replaces the global allocation functions with counting ones
// and runs the control core and the plant emulator through the paper's experiment.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "tribo/control/axis_controller.hpp"
#include "tribo/plant/emulator.hpp"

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
// The paper's experiment, 20 s: the plant emulator and the control core, the command 50 us after each sample.
void run_paper_experiment(control::AxisController& ctl, plant::PlantEmulator& emu) {
  const control::SquareWave ref{0.0, 1.1, 4.0};
  for (int k = 1; k <= 20000; ++k) {
    const std::int64_t t = k * 1'000'000LL;
    const plant::PlantSample s = emu.sample(t);
    const control::CycleOutput out =
        ctl.step({s.seq, t, s.position_m, s.velocity_mps, s.applied_force_n, ref.at((k - 1) * 1e-3)});
    emu.command({t + 50'000, static_cast<std::uint64_t>(k), s.seq, out.command_n, true});
  }
}
}  // namespace

TEST(CycleAllocations, ControlCycleAndPlantTickAllocateNothingOverThePapersExperiment) {
  for (const auto scheme : {control::Scheme::none, control::Scheme::constant, control::Scheme::position,
                            control::Scheme::asymmetric}) {
    const ProfileSet truth = paper_profile(1);
    control::AxisConfig cfg;
    cfg.scheme = scheme;
    control::AxisController ctl(cfg, truth);
    plant::PlantEmulator emu(plant::EmulatorConfig{}, truth, 0.0, 0);

    // Sanity check that the counter works at all.
    g_counting = true;
    auto* probe = new int(3);
    g_counting = false;
    delete probe;
    ASSERT_EQ(g_allocations.exchange(0), 1);

    g_counting = true;
    run_paper_experiment(ctl, emu);
    g_counting = false;
    EXPECT_EQ(g_allocations.load(), 0) << "scheme " << control::scheme_name(scheme);
  }
}

TEST(CycleAllocations, TheObserversBeyondThePaperAllocateNothingInTheCycleEither) {
  const ProfileSet truth = paper_profile(1);
  control::AxisConfig cfg;
  cfg.scheme = control::Scheme::position;
  cfg.observer.update = control::ObserverUpdate::exact;
  cfg.predict_s = 0.0005;
  cfg.standstill_breakaway = true;
  cfg.standstill_speed_mps = 0.01;
  cfg.phase_candidates = 64;
  cfg.learn_bins = 100;
  control::AxisController ctl(cfg, truth);
  plant::PlantEmulator emu(plant::EmulatorConfig{}, truth, 0.0, 0);
  g_allocations = 0;
  g_counting = true;
  run_paper_experiment(ctl, emu);
  g_counting = false;
  EXPECT_EQ(g_allocations.load(), 0);
}
