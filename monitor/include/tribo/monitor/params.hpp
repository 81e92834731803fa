#pragma once
// The monitor's parameters, composed into the registry's process-wide sections (tribo/params/params.hpp):
// rt.monitor_cpu and run.foxglove_port. Setup only.
#include "tribo/common/param_registry.hpp"

namespace tribo::monitor {

// In rt: where the monitor runs (it is no real-time process: no priority, no locked memory).
struct MonitorRt {
  int cpu = 0;  // -1 = any

  static param::Section<MonitorRt> param_specs() {
    return {param::number(&MonitorRt::cpu, "monitor_cpu", "1", -1, 1023, "CPU of the monitor, -1 = any")};
  }
};

// In run: the live view.
struct LiveView {
  int foxglove_port = 8765;  // 0 = off

  static param::Section<LiveView> param_specs() {
    return {param::number(&LiveView::foxglove_port, "foxglove_port", "1", 0, 65535,
        "the monitor serves the Foxglove WebSocket protocol on this TCP port (Foxglove's own 8765): the live view; "
        "0 = off")};
  }
};

}  // namespace tribo::monitor
