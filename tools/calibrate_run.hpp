#pragma once
// What every `tribo calibrate` procedure shares: its parameters, the scan in a cycle thread of its own with its
// progress for the front end, where the table is, and the progress bar.
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <thread>
#include <type_traits>

#include "tools/calibrate.hpp"
#include "tools/calibrate_plant.hpp"
#include "tribo/calibrate/breakaway.hpp"
#include "tribo/calibrate/run.hpp"
#include "tribo/common/plant_interface.hpp"
#include "tribo/params/params.hpp"

namespace tribo::calibrate_tool {

inline Params load(const Options& o) {
  Params p;
  for (const auto& file : o.config_files) load_params_yaml(file, p);
  for (const auto& s : o.sets) set_param(s, p);
  validate(p);
  if (o.axis < 0 || o.axis >= p.run.axes) throw std::invalid_argument("--axis must name one of the run.axes axes");
  return p;
}

// A scan, publishing its progress in atomics after every step for the front end's thread, which reads only those
// until the cycle thread has finished (run_with_progress), then the scan itself.
template <typename Scan>
class Progress {
 public:
  explicit Progress(Scan& scan) : scan_(scan) {}
  // RT-safe: the scan's step and relaxed stores.
  double step(double t, double x, double v, double f) noexcept {
    const double u = scan_.step(t, x, v, f);
    publish();
    return u;
  }
  // RT-safe if the scan's is.
  template <typename S = Scan, std::enable_if_t<calibrate::detail::observes<S>::value, int> = 0>
  void observe(const PlantReading& s) noexcept {
    scan_.observe(s);
  }
  // RT-safe.
  void abort(const char* reason) noexcept {
    scan_.abort(reason);
    publish();
  }
  bool finished() const noexcept { return scan_.finished(); }

  std::atomic<double> fraction{0.0}, elapsed_s{0.0}, remaining_s{std::nan("")};
  std::atomic<int> position{0};
  std::atomic<std::size_t> count{0};  // breakaways final below this index

 private:
  // RT-safe.
  void publish() noexcept {
    fraction.store(scan_.progress(), std::memory_order_relaxed);
    if constexpr (std::is_same_v<Scan, calibrate::BreakawayScan>) {
      elapsed_s.store(scan_.elapsed_s(), std::memory_order_relaxed);
      remaining_s.store(scan_.remaining_s(), std::memory_order_relaxed);
      position.store(scan_.current_position(), std::memory_order_relaxed);
      count.store(scan_.count(), std::memory_order_release);
    }
  }
  Scan& scan_;
};

// Runs the scan against the plant in a cycle thread of its own (SCHED_FIFO when live), calling tick(progress)
// from this thread about every 100 ms and once at the end. Returns the table time taken, s.
template <typename Scan, typename Tick>
double run_with_progress(Scan& scan, CalibrationPlant& plant, double max_s, Tick tick) {
  Progress<Scan> progress(scan);
  std::atomic<bool> done{false};
  double table_s = 0.0;
  std::thread cycle([&] {
    plant.promote_cycle_thread();
    calibrate::RunLimits limits;
    limits.max_s = max_s;
    table_s = calibrate::run_scan(progress, plant.plant(), limits);
    done.store(true, std::memory_order_release);
  });
  while (!done.load(std::memory_order_acquire)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    tick(progress);
  }
  cycle.join();
  tick(progress);
  return table_s;
}

// The table's position now: the plant's first sample.
inline double position_now(PlantInterface& plant) {
  PlantReading s;
  if (!plant.read(s, 5.0)) throw std::runtime_error(plant.why_not());
  return s.position_m;
}

inline void progress_bar(double fraction, const std::string& what) {
  static int last_decile = -1;
  const int width = 30;
  const int filled = static_cast<int>(std::lround(fraction * width));
  if (isatty(STDERR_FILENO)) {
    std::fprintf(stderr, "\r[%s%s] %3.0f %% %s   ", std::string(static_cast<std::size_t>(filled), '#').c_str(),
                 std::string(static_cast<std::size_t>(width - filled), '.').c_str(), 100.0 * fraction, what.c_str());
    std::fflush(stderr);
  } else if (static_cast<int>(fraction * 10) != last_decile) {
    last_decile = static_cast<int>(fraction * 10);
    std::fprintf(stderr, "%3.0f %% %s\n", 100.0 * fraction, what.c_str());
  }
}

}  // namespace tribo::calibrate_tool
