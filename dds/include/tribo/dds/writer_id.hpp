#pragma once
#include <fastdds/dds/common/InstanceHandle.hpp>

#include <cstdint>

namespace tribo::dds {

// RT-safe. A stable 64-bit id of a DDS writer (FNV-1a of its 16-byte handle): AxisState.command_source, and
// how the plant and the controller tell one peer from another.
inline std::uint64_t writer_id(const eprosima::fastdds::dds::InstanceHandle_t& handle) noexcept {
  std::uint64_t h = 1469598103934665603ULL;
  for (int i = 0; i < 16; ++i) h = (h ^ handle.value[i]) * 1099511628211ULL;
  return h;
}

}  // namespace tribo::dds
