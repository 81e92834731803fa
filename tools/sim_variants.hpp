#pragma once
// The schemes tribo-sim's comparisons run (tools/sim_main.cpp, tools/sim_circle.cpp): each a name and the
// settings it lays over the base parameters.
#include <string>
#include <vector>

#include "tribo/params/params.hpp"

namespace tribo::tools {

struct Variant {
  const char* name;
  std::vector<std::string> sets;  // "PREDICT" is replaced by the scenario's delay + half a period
};

// A setting of a scenario or variant: "section.key=value", or "@file.yaml" (a parameter file overlaid).
inline void apply_setting(const std::string& s, Params& p) {
  if (!s.empty() && s[0] == '@') {
    load_params_yaml(s.substr(1), p);
  } else {
    set_param(s, p);
  }
}

// The paper's method (the position scheme, the Euler update, the controller's own command as the observer's
// input: the defaults, named so that a --config cannot change them), and it with more settings.
inline std::vector<std::string> paper_method(std::vector<std::string> extra = {}) {
  std::vector<std::string> v = {"controller.scheme=position", "controller.observer_update=euler",
                                "controller.observer_input=command"};
  v.insert(v.end(), extra.begin(), extra.end());
  return v;
}

}  // namespace tribo::tools
