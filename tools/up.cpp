// tribo up: the whole system on this host. The monitor and the controller(s) first; the plant once the monitor
// reports ready (it matched a controller's status), so the record starts at the first cycle; against the virtual
// drive, the bridge once the drive's port is bound. Readiness is the notify protocol (supervisor.hpp), not a sleep.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <thread>

#include <unistd.h>

#include "tools/commands.hpp"
#include "tools/supervisor.hpp"
#include "tribo/params/params.hpp"
#include "tribo/common/signals.hpp"

namespace tribo::commands {
namespace {
// How long a process may take to become ready before the next starts anyway (with a warning): discovery takes
// about 0.1-0.5 s here; a loaded machine may take longer.
constexpr double kReadyTimeoutS = 10.0;

void wait_ready(up::Supervisor& s, up::Child& c, const char* what) {
  const auto t0 = std::chrono::steady_clock::now();
  if (s.wait_ready(c, kReadyTimeoutS)) {
    std::fprintf(stderr, "[tribo] %s ready after %.2f s (%s)\n", c.name.c_str(),
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), what);
  } else if (c.running) {
    std::fprintf(stderr, "[tribo] %s not ready within %.0f s (%s): starting the next anyway\n", c.name.c_str(),
                 kReadyTimeoutS, what);
  }
}
}  // namespace

int up(const UpOptions& o) {
  Params params;
  for (const auto& file : o.configs) load_params_yaml(file, params);
  for (const auto& s : o.sets) set_param(s, params);
  validate(params);  // fail here, before anything starts, with the same message the processes would give
  std::vector<std::string> common;
  for (const auto& file : o.configs) common.insert(common.end(), {"--config", file});
  for (const auto& s : o.sets) common.insert(common.end(), {"--set", s});
  if (!o.qos.empty()) common.insert(common.end(), {"--qos", o.qos});
  if (!o.secure_dir.empty()) common.insert(common.end(), {"--secure", o.secure_dir});
  const std::string out_dir = o.out.empty() ? params.run.out_dir : o.out;
  const double duration_s = o.duration_s.value_or(params.run.duration_s);
  if (o.realtime_pace && !o.lockstep) throw std::invalid_argument("--realtime-pace paces a lockstep run: add --lockstep");
  // Lockstep: the plant runs the duration on its own clock and ends the run; the others run until it has.
  const bool lockstep = o.lockstep || params.plant.clock == plant::ClockMode::lockstep;
  if (lockstep && o.plant != "sim" && o.plant != "virtual-drive") {
    throw std::invalid_argument("--lockstep needs --plant sim or virtual-drive: a real drive runs on its own clock");
  }
  if (o.lockstep) common.insert(common.end(), {"--set", "plant.clock=lockstep"});
  if (o.realtime_pace) common.insert(common.end(), {"--set", "plant.lockstep_pace=on"});
  if (o.machines < 1 || o.machines > 64 || params.run.machine + o.machines - 1 > 1'000'000) {
    throw std::invalid_argument("--machines " + std::to_string(o.machines) + ": give 1 to 64 (machine ids up to "
                                "1000000 from run.machine on)");
  }
  if (o.machines > 1 && o.plant != "sim") {
    throw std::invalid_argument("--machines " + std::to_string(o.machines) + " needs --plant sim: each drive is its "
                                "own machine, with its own drive.* file (start each with its run.machine)");
  }

  up::Supervisor processes;
  std::fprintf(stderr, "[tribo] starting %d machine%s: monitor on CPU %d, controller (FIFO %d) on CPU %d, plant "
               "(FIFO %d) on CPU %d%s; run directory %s\n", o.machines, o.machines == 1 ? "" : "s",
               params.rt.monitor.cpu, params.rt.controller_priority, params.rt.controller_cpu,
               params.rt.plant_priority, params.rt.plant_cpu,
               o.machines > 1 ? " for the first machine (unless rt.* says otherwise, the others on the CPUs in turn, their plants "
                                "spread over the period; one monitor for all)" : "",
               out_dir.c_str());
  long rmem_max = 0;
  if (o.machines > 1 && (std::ifstream("/proc/sys/net/core/rmem_max") >> rmem_max) && rmem_max < (4L << 20)) {
    std::fprintf(stderr, "[tribo] net.core.rmem_max is %ld bytes: the monitor gets every machine's status records "
                 "into a socket the kernel keeps that small, so they overflow and are sent again (qos.xml asks 4 MiB); "
                 "raise it: sysctl -w net.core.rmem_max=4194304\n", rmem_max);
  }
  // Each machine's arguments: several machines, each its run.machine, its plant's phase and CPU.
  std::vector<std::vector<std::string>> machine_args;
  const long cpus = sysconf(_SC_NPROCESSORS_ONLN);
  for (int i = 0; i < o.machines; ++i) {
    auto& mine = machine_args.emplace_back(common);
    if (o.machines == 1) break;
    mine.insert(mine.end(), {"--set", "run.machine=" + std::to_string(params.run.machine + i)});
    // Their plants tick i/N of a period apart: no two machines of this host wake at once.
    if (params.rt.plant_phase < 0.0) {
      mine.insert(mine.end(), {"--set", "rt.plant_phase=" + std::to_string(static_cast<double>(i) / o.machines)});
    }
    // A machine's plant and controller share a CPU (as one machine's do); the machines take the CPUs in turn
    // from that one on, so that each CPU holds as few as can be (measured: tribo bench fleet, docs/timing.md).
    if (params.rt.plant_cpu >= 0 && params.rt.plant_cpu == params.rt.controller_cpu && cpus > 1) {
      const std::string cpu = std::to_string((params.rt.plant_cpu + i) % cpus);
      mine.insert(mine.end(), {"--set", "rt.plant_cpu=" + cpu, "--set", "rt.controller_cpu=" + cpu});
    }
  }
  // One monitor records every machine (each into machine-M/ of the run directory): each status record reaches it
  // once, where a monitor per machine would each receive every machine's and drop the others' (tribo bench fleet).
  up::Child* monitor = nullptr;
  if (o.monitor) {
    auto args = common;
    args.insert(args.end(), {"--out", out_dir});
    if (o.machines > 1) args.insert(args.end(), {"--machines", std::to_string(o.machines)});
    if (o.raw_topics) args.push_back("--raw-topics");
    monitor = &processes.start("tribo-monitor", args);
  }
  for (const auto& mine : machine_args) {
    if (stop_requested()) break;
    processes.start("tribo-controller", mine);
    if (o.standby) {
      auto args = mine;
      args.insert(args.end(), {"--set", "controller.role=standby"});
      processes.start("tribo-controller", args);
    }
  }
  if (monitor != nullptr && !stop_requested()) {
    wait_ready(processes, *monitor, o.machines == 1 ? "it matched the controller's status"
                                                    : "it matched every machine's controller's status");
  }
  std::vector<const up::Child*> plants;
  for (const auto& mine : machine_args) {
    // A stop during the start: nothing more is started, and what runs is stopped below.
    if (stop_requested()) break;
    auto args = mine;
    if (o.plant == "sim") {
      if (lockstep && duration_s > 0) args.insert(args.end(), {"--duration", std::to_string(duration_s)});
      plants.push_back(&processes.start("tribo-plant-sim", args));
      continue;
    }
    if (o.plant == "virtual-drive") {
      wait_ready(processes, processes.start("tribo-virtual-drive", mine), "its port is open");
      // Against tribo-virtual-drive the bridge also reads the simulated table's true friction, for the report.
      args.insert(args.end(), {"--set", "drive.simulated_friction=on"});
    }
    if (lockstep && duration_s > 0) args.insert(args.end(), {"--duration", std::to_string(duration_s)});
    plants.push_back(&processes.start("tribo-drive-bridge", args));
  }

  const auto start = std::chrono::steady_clock::now();
  bool failed = false;
  std::size_t plants_done = 0;
  while (!stop_requested()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (const up::Child* c = processes.exited()) {
      if (lockstep && std::find(plants.begin(), plants.end(), c) != plants.end() && c->ok()) {
        if (++plants_done < plants.size()) continue;
        std::fprintf(stderr, "[tribo] the lockstep plant%s ran %s %.3f s\n", plants.size() == 1 ? "" : "s",
                     plants.size() == 1 ? "its" : "their", duration_s);
        break;
      }
      std::fprintf(stderr, "[tribo] %s exited unexpectedly (status %d): stopping the others\n", c->name.c_str(),
                   c->status);
      failed = true;
      break;
    }
    if (!lockstep && duration_s > 0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >= duration_s) {
      break;
    }
  }
  std::fprintf(stderr, "[tribo] stopping\n");
  // Plant first (the table stops being driven by a clock), then the controller, then the monitor, which records
  // to the end and writes the report.
  const bool stopped_ok = processes.stop_all(5.0, 120.0);
  return failed || !stopped_ok ? 1 : 0;
}

}  // namespace tribo::commands
