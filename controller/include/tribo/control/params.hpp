#pragma once
// The controller section of the parameters (`tribo params`, keys controller.*): the configurations of the control
// core's stages, the envelope, the plant supervisor and the session, each listing its own parameters beside its
// members (their initialisers are the defaults). params/ composes this section with the others into the registry.
#include <string>

#include "tribo/common/param_registry.hpp"
#include "tribo/control/axis_controller.hpp"
#include "tribo/control/axis_session.hpp"
#include "tribo/control/envelope.hpp"
#include "tribo/control/plant_supervisor.hpp"

namespace tribo::control {

struct ControllerParams {
  AxisConfig axis;              // the scheme, the PD gains and the stages of the cycle
  EnvelopeLimits envelope;      // where the axis may go
  std::string profile = "plant";  // the model profile: the plant's own ("plant") or a profile CSV
  SupervisorConfig supervisor;  // when a plant may be driven
  SessionConfig session;        // the policy around them: the role, the observer after an enable

  static param::Section<ControllerParams> param_specs() {
    using C = ControllerParams;
    return param::Section<C>()
        .with(&C::axis, AxisConfig::param_specs())
        .with(&C::envelope, EnvelopeLimits::param_specs())
        .add(param::text(&C::profile, "profile",
            "'plant' (the plant's profile, as if measured exactly) or a profile CSV path; {axis} in it is the "
            "axis number, for a scan per axis (runs/cal-{axis}/profile.csv)"))
        .with(&C::supervisor, SupervisorConfig::param_specs())
        .with(&C::session, SessionConfig::param_specs());
  }

  // The configurations with what the rest of the run decides: the sample period, and the envelope's speed for
  // the command shaper's speed limit.
  AxisConfig axis_config(double period_s) const {
    AxisConfig a = axis;
    a.period_s = period_s;
    a.standstill.period_s = period_s;
    a.output.max_speed_mps = envelope.max_speed_mps;
    return a;
  }
  SupervisorConfig supervisor_config(double period_s) const {
    SupervisorConfig s = supervisor;
    s.period_s = period_s;
    return s;
  }
};

}  // namespace tribo::control
