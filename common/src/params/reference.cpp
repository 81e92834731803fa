// The parameters of section `reference`: the reference trajectory's (control/trajectory.hpp). Part of the one registry (params.hpp).
#include "param_spec.hpp"

namespace tribo::param_specs {

std::vector<ParamSpec> reference_params() {
  return {
      TRIBO_TEXT(reference, shape, "square|sine|circle",
          "square: the paper's; sine: low to high and back once per period; circle: the ISO 230-4 circular "
          "test, axes 2k and 2k+1 as X and Y"),
      TRIBO_NUMBER(reference, low_m, "m", -1e3, 1e3,
          "square wave and sine: low level; circle: where both axes start (the circle's 180 deg point)"),
      TRIBO_NUMBER(reference, high_m, "m", -1e3, 1e3, "square wave and sine: high level"),
      TRIBO_NUMBER(reference, period_s, "s", 1e-3, 1e5, "square wave and sine: period"),
      TRIBO_NUMBER(reference, radius_m, "m", 1e-4, 10.0, "circle: radius"),
      TRIBO_NUMBER(reference, feed_mps, "m/s", 1e-5, 10.0, "circle: path speed (feed)"),
      TRIBO_NUMBER(reference, lead_in_s, "s", 0.0, 100.0,
          "circle: the feed ramps up from rest over this time (constant angular acceleration)"),
  };
}

}  // namespace tribo::param_specs
