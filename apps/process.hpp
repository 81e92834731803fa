#pragma once
// apps/: the main() of each tribo process (controller, plant-sim, drive bridge, virtual drive, monitor), the top
// of the house: each reads the one registry (params/) and runs its module's node on DDS. This file is what every
// one of them does first, once: its stop handlers before anything else, the common command line (dds/node.hpp:
// --config, --set, --qos, --secure, --role) beside its own options, logging under its name, the parameters read
// and checked, and one error path (a bad parameter or a failed set-up is logged, and the process exits 1).
#include <CLI/CLI.hpp>

#include <functional>
#include <string>

#include "tribo/common/rt.hpp"
#include "tribo/dds/node.hpp"
#include "tribo/params/params.hpp"

namespace tribo::apps {

class Process {
 public:
  // Setup: the stop handlers (first: a stop during the set-up is kept, common/signals.hpp) and the common
  // options. name: the logger's (spdlog's) name of the process.
  Process(std::string name, const std::string& description);

  // The command line, for the process's own options before run().
  CLI::App& app() noexcept { return app_; }
  const dds::CommonOptions& common() const noexcept { return common_; }

  // Parses the command line, logs under the process's name, reads the parameters (the defaults, the files, the
  // overrides; validated) and returns body(params). The command line's own exit code for --help or a bad option;
  // 1 once an exception of the parameters or the body is logged.
  int run(int argc, char** argv, const std::function<int(const Params&)>& body);

 private:
  std::string name_;
  CLI::App app_;
  dds::CommonOptions common_;
};

// The real-time requests (common/rt.hpp) of a plant process (tribo-plant-sim, tribo-drive-bridge,
// tribo-virtual-drive), of the controller and of the monitor, from the rt section.
RtRequest plant_realtime(const RtParams& rt);
RtRequest controller_realtime(const RtParams& rt);
RtRequest monitor_realtime(const RtParams& rt);

}  // namespace tribo::apps
