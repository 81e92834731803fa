#pragma once
// The one registry of tribo's parameters, composed from the sections the modules own: plant (plant/params.hpp),
// controller (control/params.hpp: the stages, the envelope, the supervisor, the session), drive
// (drive/params.hpp), reference (control/trajectory.hpp), and the process-wide rt and run sections here. A run's
// parameters come from the defaults (each member's initialiser), then YAML files (`--config`), then `--set
// key=value` flags, and are validated once at start-up; an unknown key or a value out of range is refused with a
// message naming it. `tribo params` prints the table (docs/parameters.md). Setup only.
#include <array>
#include <iosfwd>
#include <string>
#include <vector>

#include "tribo/common/param_registry.hpp"
#include "tribo/common/profile.hpp"
#include "tribo/common/vocabulary.hpp"
#include "tribo/control/params.hpp"
#include "tribo/control/trajectory.hpp"
#include "tribo/drive/params.hpp"
#include "tribo/monitor/params.hpp"
#include "tribo/plant/params.hpp"

namespace tribo {

// rt.memory_lock: lock each page from its first use, or every mapped page at start.
enum class MemoryLock { touched, all };
constexpr std::array<const char*, 2> choice_names(MemoryLock) { return {"touched", "all"}; }
// rt.controller_wait: how the controller's cycle is woken.
enum class ControllerWait { listener, waitset };
constexpr std::array<const char*, 2> choice_names(ControllerWait) { return {"listener", "waitset"}; }

struct RtParams {
  double period_s = 0.001;         // plant clock period, s
  int plant_priority = 80;         // SCHED_FIFO priority of tribo-plant-sim, 0 = SCHED_OTHER
  int controller_priority = 80;    // SCHED_FIFO priority of tribo-controller, 0 = SCHED_OTHER
  MemoryLock memory_lock = MemoryLock::touched;
  int plant_cpu = 1;               // CPU of the plant, -1 = any
  int controller_cpu = 1;          // CPU of the controller, -1 = any
  double plant_phase = -1.0;       // where in the period the plant ticks (a fraction, on the grid), < 0: anywhere
  monitor::MonitorRt monitor;      // the monitor's CPU
  ControllerWait controller_wait = ControllerWait::listener;

  static param::Section<RtParams> param_specs() {
    using R = RtParams;
    return param::Section<R>{
        param::number(&R::period_s, "period_s", "s", 1e-4, 0.1, "plant clock period (1 kHz = 0.001)"),
        param::number(&R::plant_priority, "plant_priority", "1", 0, 99, "SCHED_FIFO priority of the plant, 0 = none"),
        param::number(&R::controller_priority, "controller_priority", "1", 0, 99,
            "SCHED_FIFO priority of the controller, 0 = none"),
        param::choice(&R::memory_lock, "memory_lock", "the real-time processes' locked memory: touched = each page "
            "from its first use on (mlockall "
            "MCL_ONFAULT; what set-up and warm-up touch stays resident, about 25 MB for the controller); all = "
            "every mapped page resident from the start (about 40 MB), so that not even a path first taken late "
            "faults"),
        param::number(&R::plant_cpu, "plant_cpu", "1", -1, 1023, "CPU of the plant, -1 = any"),
        param::number(&R::controller_cpu, "controller_cpu", "1", -1, 1023, "CPU of the controller, -1 = any"),
        param::number(&R::plant_phase, "plant_phase", "1", -1.0, 0.999999,
            "where in the period a realtime plant ticks, as a fraction of the period after a whole multiple of it "
            "on CLOCK_MONOTONIC (tribo up --machines N gives machine i i/N, so that the machines of one host never "
            "wake together); negative: wherever it starts"),
    }
        .with(&R::monitor, monitor::MonitorRt::param_specs())
        .add(param::choice(&R::controller_wait, "controller_wait", "controller cycle runs in the Fast DDS receive "
            "thread (listener) or a thread of ours on a WaitSet"));
  }
};

struct RunParams {
  double duration_s = 20.0;        // length of a timed run, s (0 = until Ctrl-C for live runs)
  int domain_id = 17;              // DDS domain (not 0: ROS 2's default)
  Network network = Network::host; // DDS on this host only, or on the network (every interface)
  int axes = 1;                    // axes served by the plant and the controller (ids 0 .. axes-1)
  int machine = 0;                 // the machine's id: the key of its state and command samples
  monitor::LiveView live;          // the monitor's live view (Foxglove WebSocket protocol)
  std::string out_dir = "runs/latest"; // where records and reports go

  static param::Section<RunParams> param_specs() {
    using R = RunParams;
    return param::Section<R>{
        param::number(&R::duration_s, "duration_s", "s", 0.0, 1e6, "length of a timed run, 0 = until Ctrl-C"),
        param::number(&R::domain_id, "domain_id", "1", 0, 232,
            "DDS domain id (default 17: not 0, where every ROS 2 system on the network is by default)"),
        param::choice(&R::network, "network", "host: discovery never leaves this host (multicast with a time to "
            "live of 0, unicast on the loopback), so that no other tribo on the network joins this machine's loop, "
            "and a participant of another host that announces itself is logged and its commands refused as a "
            "stranger's; subnet: DDS on every interface "
            "with multicast discovery (a loop over several hosts)"),
        param::number(&R::axes, "axes", "1", 1, 64, "axes of the machine, served by its plant and its controller"),
        param::number(&R::machine, "machine", "1", 0, 1000000,
            "the machine's id: its plant publishes every axis of a tick in one sample keyed by it, and a "
            "controller, plant or monitor reads only its machine's samples of every topic"),
    }
        .with(&R::live, monitor::LiveView::param_specs())
        .add(param::text(&R::out_dir, "out_dir", "directory for records and reports"));
  }
};

using control::ControllerParams;
using drive::DriveParams;
using plant::PlantParams;

struct Params {
  PlantParams plant;
  ControllerParams controller;
  DriveParams drive;
  control::Trajectory reference;
  RtParams rt;
  RunParams run;
};

// Every section's parameters, in the order `tribo params` prints them.
const param::Registry<Params>& registry();

// Overlays a YAML file (nested maps, keys as in the table) onto `params`. Throws std::invalid_argument.
void load_params_yaml(const std::string& path, Params& params);
// The same from text (source_name names it in errors). Throws std::invalid_argument.
void parse_params_yaml(const std::string& text, const std::string& source_name, Params& params);
// Applies one "section.key=value" override. Throws std::invalid_argument.
void set_param(const std::string& assignment, Params& params);
// Checks every cross-field rule. Throws std::invalid_argument listing each problem.
void validate(const Params& params);
// Defaults, then the files in order, then the overrides; validated. Throws std::invalid_argument.
Params load_params(const std::vector<std::string>& config_files, const std::vector<std::string>& overrides);
// The table: key, default, unit, range, meaning (for `tribo params` and docs/parameters.md).
void print_param_table(std::ostream& out);
// The parameters as YAML that load_params_yaml reads back (recorded with every run).
std::string params_to_yaml(const Params& params);

// The controller's model profile of an axis: controller.profile = plant is the plant's before its shift (as it
// was measured; plant::plant_profile), or a profile CSV ("{axis}" in its path replaced by the axis number).
using plant::plant_profile;
ProfileSet controller_profile(const Params& params, unsigned axis = 0);

}  // namespace tribo
