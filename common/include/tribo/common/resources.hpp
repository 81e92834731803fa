#pragma once
// What a process costs, sampled every 100 ms by a helper thread (at SCHED_OTHER) so the cycle only reads
// atomics: CPU time, resident memory, minor page faults (getrusage, as ROS 2's rttest reports them).
#include <atomic>
#include <cstdint>
#include <thread>

namespace tribo {

class ResourceSampler {
 public:
  ResourceSampler();   // starts sampling
  ~ResourceSampler();  // stops
  ResourceSampler(const ResourceSampler&) = delete;
  ResourceSampler& operator=(const ResourceSampler&) = delete;

  // RT-safe: relaxed atomic reads.
  double cpu_time_ms() const noexcept { return cpu_time_ms_.load(std::memory_order_relaxed); }
  double rss_kib() const noexcept { return rss_kib_.load(std::memory_order_relaxed); }
  double minor_faults() const noexcept { return minor_faults_.load(std::memory_order_relaxed); }

 private:
  void sample();

  std::atomic<double> cpu_time_ms_{0.0};
  std::atomic<double> rss_kib_{0.0};
  std::atomic<double> minor_faults_{0.0};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace tribo
