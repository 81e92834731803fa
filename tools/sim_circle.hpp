#pragma once
// tribo-sim --compare on a circle (tools/sim_circle.cpp).
#include <string>

#include "tribo/params/params.hpp"

namespace tribo::tools {

// The circular test (ISO 230-4) of each scheme of the comparison on the base parameters' circle, read by a
// ballbar on the tables and at the encoder: circle.md, circle.json, circle.png in out_dir; each command delay_s
// after its sample. Throws std::invalid_argument when the base has no circle.
int compare_circle(const Params& base, const std::string& out_dir, double delay_s);

}  // namespace tribo::tools
