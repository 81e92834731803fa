#include "fastdds_log.hpp"

#include <spdlog/spdlog.h>

#include <atomic>

namespace tribo::dds {
namespace fdds = eprosima::fastdds::dds;

namespace {
std::atomic<std::uint64_t> g_oversized{0};
}  // namespace

std::uint64_t fastdds_oversized_samples() { return g_oversized.load(std::memory_order_relaxed); }

void FastDdsLog::Consume(const fdds::Log::Entry& entry) {
  if (entry.message.find("is larger than the history payload size") != std::string::npos) {
    g_oversized.fetch_add(1, std::memory_order_relaxed);
  }
  const std::string category = entry.context.category != nullptr ? entry.context.category : "";
  // A participant without DDS-Security leaving a secure domain: its departure (a key-only DATA(p) dispose of 28
  // bytes) is not a message this participant's discovery reads, and Fast DDS warns twice about each. Nothing is
  // wrong; the refused participant was never admitted. Said once, in words, then counted silently.
  if (entry.message.find("too large key-only data") != std::string::npos ||
      entry.message.find("Problem getting the key of the change") != std::string::npos) {
    if (departures_++ == 0) {
      spdlog::info("Fast DDS {}: {} (a participant without DDS-Security left this domain; its departure notice is "
                   "not readable here and is ignored: harmless, logged once)", category, entry.message);
    }
    return;
  }
  if (seen_.size() > 256) seen_.clear();
  const std::uint64_t n = ++seen_[category + ' ' + entry.message];
  std::uint64_t shown = 1;
  while (shown < n) shown *= 10;
  if (shown != n) return;
  const auto level = entry.kind == fdds::Log::Kind::Error     ? spdlog::level::err
                     : entry.kind == fdds::Log::Kind::Warning ? spdlog::level::warn
                                                              : spdlog::level::info;
  if (n == 1) {
    spdlog::log(level, "Fast DDS {}: {}", category, entry.message);
  } else {
    spdlog::log(level, "Fast DDS {}: {} ({} times so far)", category, entry.message, n);
  }
}

}  // namespace tribo::dds
