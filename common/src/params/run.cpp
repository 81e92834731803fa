// The parameters of section `run`: the run's: domain, machine, axes, duration, output. Part of the one registry (params.hpp).
#include "param_spec.hpp"

namespace tribo::param_specs {

std::vector<ParamSpec> run_params() {
  return {
      TRIBO_NUMBER(run, duration_s, "s", 0.0, 1e6, "length of a timed run, 0 = until Ctrl-C"),
      TRIBO_NUMBER(run, domain_id, "1", 0, 232,
          "DDS domain id (default 17: not 0, where every ROS 2 system on the network is by default)"),
      TRIBO_NUMBER(run, axes, "1", 1, 64, "axes of the machine, served by its plant and its controller"),
      TRIBO_NUMBER(run, machine, "1", 0, 1000000,
          "the machine's id: its plant publishes every axis of a tick in one sample keyed by it, and a "
          "controller or plant refuses another machine's samples"),
      TRIBO_NUMBER(run, foxglove_port, "1", 0, 65535,
          "the monitor serves the Foxglove WebSocket protocol on this TCP port (Foxglove's own 8765): the live view; "
          "0 = off"),
      TRIBO_TEXT(run, out_dir, "", "directory for records and reports"),
  };
}

}  // namespace tribo::param_specs
