#include "process.hpp"

#include <spdlog/spdlog.h>

#include <exception>
#include <utility>

#include "tribo/common/signals.hpp"

namespace tribo::apps {

Process::Process(std::string name, const std::string& description) : name_(std::move(name)), app_(description) {
  install_stop_handlers();
  dds::add_common_options(app_, common_);
}

int Process::run(int argc, char** argv, const std::function<int(const Params&)>& body) {
  try {
    app_.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app_.exit(e);
  }
  dds::setup_logging(name_);
  try {
    return body(load_params(common_.config_files, common_.overrides));
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
}

RtRequest plant_realtime(const RtParams& rt) {
  return RtRequest{rt.plant_priority, rt.plant_cpu, true, false, rt.memory_lock == MemoryLock::all};
}

RtRequest controller_realtime(const RtParams& rt) {
  return RtRequest{rt.controller_priority, rt.controller_cpu, true, true, rt.memory_lock == MemoryLock::all};
}

RtRequest monitor_realtime(const RtParams& rt) { return RtRequest{0, rt.monitor.cpu, false}; }

}  // namespace tribo::apps
