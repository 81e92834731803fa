// The parameters of section `rt`: the real-time settings of every process. Part of the one registry (params.hpp).
#include "param_spec.hpp"

namespace tribo::param_specs {

std::vector<ParamSpec> rt_params() {
  return {
      TRIBO_NUMBER(rt, period_s, "s", 1e-4, 0.1, "plant clock period (1 kHz = 0.001)"),
      TRIBO_NUMBER(rt, plant_priority, "1", 0, 99, "SCHED_FIFO priority of the plant, 0 = none"),
      TRIBO_NUMBER(rt, controller_priority, "1", 0, 99,
          "SCHED_FIFO priority of the controller, 0 = none"),
      TRIBO_TEXT(rt, memory_lock, "touched|all",
          "the real-time processes' locked memory: touched = each page from its first use on (mlockall "
          "MCL_ONFAULT; what set-up and warm-up touch stays resident, about 25 MB for the controller); all = "
          "every mapped page resident from the start (about 40 MB), so that not even a path first taken late "
          "faults"),
      TRIBO_NUMBER(rt, plant_cpu, "1", -1, 1023, "CPU of the plant, -1 = any"),
      TRIBO_NUMBER(rt, controller_cpu, "1", -1, 1023, "CPU of the controller, -1 = any"),
      TRIBO_NUMBER(rt, monitor_cpu, "1", -1, 1023, "CPU of the monitor, -1 = any"),
      TRIBO_TEXT(rt, controller_wait, "listener|waitset",
          "controller cycle runs in the Fast DDS receive thread (listener) or a thread of ours on a WaitSet"),
  };
}

}  // namespace tribo::param_specs
