#include "tribo/common/resources.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>

#include "tribo/common/rt.hpp"

namespace tribo {

ResourceSampler::ResourceSampler() {
  sample();
  thread_ = std::thread([this] {
    make_thread_normal();
    while (!stop_.load(std::memory_order_relaxed)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      sample();
    }
  });
}

ResourceSampler::~ResourceSampler() {
  stop_.store(true, std::memory_order_relaxed);
  if (thread_.joinable()) thread_.join();
}

void ResourceSampler::sample() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  const double cpu_ms = (static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) * 1e3) +
                        static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec) * 1e-3;
  cpu_time_ms_.store(cpu_ms, std::memory_order_relaxed);
  minor_faults_.store(static_cast<double>(ru.ru_minflt), std::memory_order_relaxed);
  if (std::FILE* f = std::fopen("/proc/self/statm", "r")) {
    unsigned long size = 0, resident = 0;
    if (std::fscanf(f, "%lu %lu", &size, &resident) == 2) {
      rss_kib_.store(static_cast<double>(resident) * static_cast<double>(sysconf(_SC_PAGESIZE)) / 1024.0,
                     std::memory_order_relaxed);
    }
    std::fclose(f);
  }
}

}  // namespace tribo
