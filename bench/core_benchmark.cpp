// Google Benchmark of the control core: one cycle (PD + observer + compensation) per axis, for N axes served
// by one controller, as the live controller runs them (one AxisController per axis). Inputs follow a moving
// table so the observer and the profile lookup do real work.
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "tribo/control/axis_controller.hpp"
#include "tribo/control/envelope.hpp"

namespace {
using namespace tribo;

// The observers beyond the paper (issue 8), one at a time and together, for their cost per cycle.
enum class Extra { none, exact, standstill, phase, learn, all };

std::vector<control::AxisController> make_axes(int n, control::Scheme scheme, Extra extra = Extra::none) {
  control::AxisConfig cfg;
  cfg.scheme = scheme;
  if (extra == Extra::exact || extra == Extra::all) cfg.estimator.observer.update = control::ObserverUpdate::exact;
  if (extra == Extra::standstill || extra == Extra::all) cfg.standstill.mode = control::StandstillMode::breakaway;
  if (extra == Extra::phase || extra == Extra::all) cfg.estimator.phase_candidates = 200;
  if (extra == Extra::learn) cfg.compensation.learn_bins = 100;
  if (extra == Extra::all) cfg.lookup.predict_s = 0.0005;
  std::vector<control::AxisController> axes;
  axes.reserve(static_cast<std::size_t>(n));
  for (int a = 0; a < n; ++a) axes.emplace_back(cfg, paper_profile(1 + static_cast<std::uint64_t>(a)));
  return axes;
}

// with_envelope: the node's motion-envelope check before each step (issue 14), as the live controller runs it.
void run(benchmark::State& state, control::Scheme scheme, Extra extra = Extra::none, bool with_envelope = false) {
  const int n = static_cast<int>(state.range(0));
  auto axes = make_axes(n, scheme, extra);
  const control::MotionEnvelope envelope(control::EnvelopeLimits{});  // the controller's defaults
  std::uint64_t k = 0;
  for (auto _ : state) {
    ++k;
    const double t = static_cast<double>(k) * 1e-3;
    for (int a = 0; a < n; ++a) {
      const double x = 0.55 + 0.5 * std::sin(t + a);
      const double v = 0.5 * std::cos(t + a);
      if (with_envelope) {
        const control::EnvelopeCheck inside = envelope.check(x, v, 1.1);
        benchmark::DoNotOptimize(inside);
        if (!inside.inside()) continue;
      }
      const control::CycleOutput out =
          axes[static_cast<std::size_t>(a)].step({k, static_cast<std::int64_t>(k) * 1'000'000, x, v, 40.0, 1.1});
      benchmark::DoNotOptimize(out);
    }
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * n);
  state.counters["ns_per_axis"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * n, benchmark::Counter::kIsRate |
                                                                         benchmark::Counter::kInvert);
}

void BM_CycleAllAxes_Position(benchmark::State& state) { run(state, control::Scheme::position); }
void BM_CycleAllAxes_Constant(benchmark::State& state) { run(state, control::Scheme::constant); }
void BM_CycleAllAxes_None(benchmark::State& state) { run(state, control::Scheme::none); }
void BM_Cycle_ExactUpdate(benchmark::State& state) { run(state, control::Scheme::position, Extra::exact); }
void BM_Cycle_Standstill(benchmark::State& state) { run(state, control::Scheme::position, Extra::standstill); }
void BM_Cycle_PhaseTracking200(benchmark::State& state) { run(state, control::Scheme::position, Extra::phase); }
void BM_Cycle_OnlineLearning(benchmark::State& state) { run(state, control::Scheme::constant, Extra::learn); }
void BM_Cycle_AllTogether(benchmark::State& state) { run(state, control::Scheme::position, Extra::all); }
void BM_CycleAllAxes_PositionWithEnvelope(benchmark::State& state) {
  run(state, control::Scheme::position, Extra::none, true);
}

}  // namespace

BENCHMARK(BM_CycleAllAxes_Position)->Arg(1)->Arg(2)->Arg(8)->Arg(32)->Arg(64);
BENCHMARK(BM_CycleAllAxes_PositionWithEnvelope)->Arg(1)->Arg(64);
BENCHMARK(BM_CycleAllAxes_Constant)->Arg(1)->Arg(64);
BENCHMARK(BM_CycleAllAxes_None)->Arg(1)->Arg(64);
BENCHMARK(BM_Cycle_ExactUpdate)->Arg(1);
BENCHMARK(BM_Cycle_Standstill)->Arg(1);
BENCHMARK(BM_Cycle_PhaseTracking200)->Arg(1);
BENCHMARK(BM_Cycle_OnlineLearning)->Arg(1);
BENCHMARK(BM_Cycle_AllTogether)->Arg(1);
BENCHMARK_MAIN();
