#include "tribo/common/params.hpp"

#include <yaml-cpp/yaml.h>

#include "params/param_spec.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <limits>
#include <map>
#include <ostream>
#include <sstream>
#include <stdexcept>
#include <type_traits>
#include <utility>
#include <variant>

namespace tribo {
namespace {
using param_specs::ParamSpec;

// Every section's parameters, in the order `tribo params` prints them.
const std::vector<ParamSpec>& specs() {
  static const std::vector<ParamSpec> table = [] {
    std::vector<ParamSpec> all;
    using namespace param_specs;
    for (auto section : {plant_params, controller_params, drive_params, reference_params, rt_params, run_params}) {
      for (ParamSpec& s : section()) all.push_back(s);
    }
    return all;
  }();
  return table;
}

// The edit distance (Levenshtein) between two keys, for the nearest ones.
std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

// The three keys nearest to `key`: by edit distance, and a key of the same section or with the same name in
// another section first among equals.
std::string nearest_keys(const std::string& key) {
  const std::string section = key.substr(0, key.find('.'));
  const std::string name = key.find('.') == std::string::npos ? key : key.substr(key.find('.') + 1);
  std::vector<std::pair<std::size_t, std::string>> ranked;
  for (const auto& s : specs()) {
    const std::string k = s.key;
    const std::string k_section = k.substr(0, k.find('.'));
    const std::string k_name = k.substr(k.find('.') + 1);
    std::size_t d = std::min(edit_distance(key, k), edit_distance(name, k_name) + (k_section == section ? 0 : 2));
    ranked.emplace_back(d, k);
  }
  std::stable_sort(ranked.begin(), ranked.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
  std::string out;
  for (std::size_t i = 0; i < ranked.size() && i < 3; ++i) {
    out += (i == 0 ? "" : i + 1 == std::min<std::size_t>(3, ranked.size()) ? " or " : ", ") + ranked[i].second;
  }
  return out;
}

const ParamSpec& find_spec(const std::string& key) {
  for (const auto& s : specs()) {
    if (key == s.key) return s;
  }
  throw std::invalid_argument("unknown parameter '" + key + "': did you mean " + nearest_keys(key) +
                              "? (`tribo params` lists them all)");
}

void assign(const ParamSpec& spec, const std::string& text, Params& params, const std::string& where) {
  const std::string prefix = where + spec.key + ": ";
  if (spec.text()) {
    const std::string choices = spec.choices;
    if (!choices.empty()) {
      bool ok = false;
      std::stringstream ss(choices);
      std::string c;
      while (std::getline(ss, c, '|')) ok = ok || c == text;
      if (!ok) throw std::invalid_argument(prefix + "'" + text + "' is not one of " + choices);
    }
    *std::get<std::string*>(spec.field(params)) = text;
    return;
  }
  std::size_t used = 0;
  double value = 0.0;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size() || !std::isfinite(value)) {
    throw std::invalid_argument(prefix + "'" + text + "' is not a finite number");
  }
  if (value < spec.min || value > spec.max) {
    std::ostringstream os;
    os << prefix << value << " " << spec.unit << " is outside [" << spec.min << ", " << spec.max << "]";
    throw std::invalid_argument(os.str());
  }
  std::visit(
      [&](auto* field) {
        using T = std::remove_pointer_t<decltype(field)>;
        if constexpr (std::is_same_v<T, double>) {
          *field = value;
        } else if constexpr (std::is_integral_v<T>) {
          if (value != std::floor(value)) throw std::invalid_argument(prefix + "'" + text + "' must be a whole number");
          // All digits: exact (a double holds integers exactly only up to 2^53); otherwise ("1e3") the whole,
          // in-range value checked above.
          if constexpr (std::is_same_v<T, std::uint64_t>) {
            *field = text.find_first_not_of("0123456789") == std::string::npos ? std::stoull(text)
                                                                                : static_cast<std::uint64_t>(value);
          } else {
            *field = static_cast<T>(value);
          }
        }
      },
      spec.field(params));
}

void overlay(const YAML::Node& node, const std::string& prefix, Params& params, const std::string& path) {
  if (!node.IsMap()) throw std::invalid_argument(path + ": '" + prefix + "' must be a map of parameters");
  std::map<std::string, int> seen;  // key -> line (YAML forbids a key twice in one map; yaml-cpp keeps both)
  for (const auto& kv : node) {
    // A key that is not a plain name (YAML allows maps and lists as keys: "? a: b") names no parameter.
    if (!kv.first.IsScalar()) {
      throw std::invalid_argument(path + ":" + std::to_string(kv.first.Mark().line + 1) +
                                  ": a key must be a plain parameter name");
    }
    const std::string key = prefix.empty() ? kv.first.as<std::string>() : prefix + "." + kv.first.as<std::string>();
    const int line = kv.first.Mark().line + 1;
    if (const auto [at, fresh] = seen.emplace(key, line); !fresh) {
      throw std::invalid_argument(path + ":" + std::to_string(line) + ": '" + key + "' is given twice (lines " +
                                  std::to_string(at->second) + " and " + std::to_string(line) +
                                  "): keep one of them");
    }
    if (kv.second.IsMap()) {
      overlay(kv.second, key, params, path);
    } else if (kv.second.IsScalar()) {
      const std::string where = path + ":" + std::to_string(kv.second.Mark().line + 1) + ": ";
      try {
        assign(find_spec(key), kv.second.as<std::string>(), params, where);
      } catch (const std::invalid_argument& e) {
        const std::string msg = e.what();
        throw std::invalid_argument(msg.rfind(where, 0) == 0 ? msg : where + msg);
      }
    } else {
      throw std::invalid_argument(path + ": '" + key + "' must be a single value");
    }
  }
}

std::string current_value(const ParamSpec& spec, Params& params) {
  std::ostringstream os;
  os << std::setprecision(12);
  std::visit(
      [&](auto* field) {
        if constexpr (std::is_same_v<decltype(field), std::string*>) {
          os << '"' << *field << '"';
        } else {
          os << *field;
        }
      },
      spec.field(params));
  return os.str();
}

}  // namespace

void load_params_yaml(const std::string& path, Params& params) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("configuration file '" + path + "' cannot be read");
  std::stringstream text;
  text << in.rdbuf();
  parse_params_yaml(text.str(), path, params);
}

void parse_params_yaml(const std::string& text, const std::string& source_name, Params& params) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument("configuration file '" + source_name + "': " + e.what());
  }
  if (root.IsNull()) return;
  overlay(root, "", params, source_name);
}

void set_param(const std::string& assignment, Params& params) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw std::invalid_argument("--set expects key=value, got '" + assignment + "'");
  }
  assign(find_spec(assignment.substr(0, eq)), assignment.substr(eq + 1), params, "--set ");
}

void validate(const Params& p) {
  std::vector<std::string> problems;
  if (p.plant.paper_max_n < p.plant.paper_min_n) problems.push_back("plant.paper_max_n must be >= plant.paper_min_n");
  if (!(p.plant.travel_min_m < p.plant.travel_max_m)) problems.push_back("plant.travel_min_m must be < plant.travel_max_m");
  if (p.plant.initial_position_m < p.plant.travel_min_m || p.plant.initial_position_m > p.plant.travel_max_m) {
    problems.push_back("plant.initial_position_m must lie within plant.travel_min_m .. plant.travel_max_m");
  }
  const auto& ref = p.reference;
  const bool circle = ref.shape == "circle";
  if (!circle && ref.high_m == ref.low_m) problems.push_back("reference.high_m must differ from reference.low_m");
  // Where the reference goes: its two levels, or the circle's extent (X in [low, low + 2R], Y in [low - R, low + R]).
  const std::pair<const char*, double> setpoints[] = {
      {circle ? "reference.low_m - reference.radius_m (the circle's lowest Y)" : "reference.low_m",
       circle ? ref.low_m - ref.radius_m : ref.low_m},
      {circle ? "reference.low_m + 2 reference.radius_m (the circle's highest X)" : "reference.high_m",
       circle ? ref.low_m + 2.0 * ref.radius_m : ref.high_m}};
  for (const auto& [key, x] : setpoints) {
    if (x < p.plant.travel_min_m || x > p.plant.travel_max_m) {
      problems.push_back(std::string(key) + " = " + std::to_string(x) +
                         " m is a setpoint beyond the end stops: it must lie within plant.travel_min_m .. "
                         "plant.travel_max_m (" + std::to_string(p.plant.travel_min_m) + " .. " +
                         std::to_string(p.plant.travel_max_m) + " m)");
    }
  }
  const auto& c = p.controller;
  if (!(c.travel_min_m < c.travel_max_m)) problems.push_back("controller.travel_min_m must be < controller.travel_max_m");
  for (const auto& [key, x] : setpoints) {
    if (x < c.travel_min_m || x > c.travel_max_m) {
      problems.push_back(std::string(key) + " = " + std::to_string(x) + " m is outside the controller's soft travel "
                         "limits controller.travel_min_m .. controller.travel_max_m (" + std::to_string(c.travel_min_m) +
                         " .. " + std::to_string(c.travel_max_m) + " m): the axis would trip at once");
    }
  }
  const double step_m = std::fabs(p.reference.high_m - p.reference.low_m);
  if (ref.shape == "square" && c.following_error_m <= step_m) {
    problems.push_back("controller.following_error_m = " + std::to_string(c.following_error_m) +
                       " m must exceed the reference's step of " + std::to_string(step_m) +
                       " m (the square wave jumps by that much): the axis would trip at every step");
  }
  if (c.c_hat_initial < 0.0) problems.push_back("controller.c_hat_initial must be >= 0 (c^ is a friction scale)");
  if (p.controller.force_limit_n > p.plant.force_limit_n) {
    problems.push_back("controller.force_limit_n must not exceed plant.force_limit_n (the plant would refuse it)");
  }
  if (p.reference.period_s < 4.0 * p.rt.period_s) problems.push_back("reference.period_s must span >= 4 periods");
  if (!(p.plant.lockstep_delay_s < p.rt.period_s)) {
    problems.push_back("plant.lockstep_delay_s must be below rt.period_s: a command takes effect before the next sample");
  }
  if (!problems.empty()) {
    std::string msg = "invalid parameters:";
    for (const auto& s : problems) msg += "\n  " + s;
    throw std::invalid_argument(msg);
  }
}

void print_param_table(std::ostream& out) {
  Params defaults;
  out << "| key | default | unit | range | meaning |\n|---|---|---|---|---|\n";
  for (const auto& s : specs()) {
    std::ostringstream range;
    if (s.text()) {
      range << (std::string(s.choices).empty() ? "text" : s.choices);
    } else {
      range << s.min << " .. " << s.max;
    }
    // Markdown: a '|' inside a cell must be escaped.
    auto cell = [](std::string text) {
      for (std::size_t i = text.find('|'); i != std::string::npos; i = text.find('|', i + 2)) text.replace(i, 1, "\\|");
      return text;
    };
    out << "| " << s.key << " | " << cell(current_value(s, defaults)) << " | " << s.unit << " | " << cell(range.str())
        << " | " << cell(s.meaning) << " |\n";
  }
}

std::string params_to_yaml(const Params& params) {
  Params copy = params;
  std::ostringstream out;
  std::string section;
  for (const auto& s : specs()) {
    const std::string key = s.key;
    const auto dot = key.find('.');
    if (key.substr(0, dot) != section) {
      section = key.substr(0, dot);
      out << section << ":\n";
    }
    out << "  " << key.substr(dot + 1) << ": " << current_value(s, copy) << "\n";
  }
  return out.str();
}

namespace {
ProfileSet shifted_by(const ProfileSet& p, double shift_m) {
  if (shift_m == 0.0) return p;
  auto move = [shift_m](const FrictionProfile& f) {
    return FrictionProfile(f.period_m(), f.origin_m() + shift_m, f.values_n());
  };
  return ProfileSet{move(p.forward), move(p.backward), p.asymmetric};
}
ProfileSet unshifted_profile(const PlantParams& plant, unsigned axis) {
  if (plant.profile == "paper") {
    return paper_profile(plant.seed + axis, plant.paper_segments, plant.paper_period_m, plant.paper_min_n,
                         plant.paper_max_n);
  }
  if (plant.profile == "ballscrew") {
    BallscrewProfileSpec spec;
    spec.seed = plant.seed + axis;
    spec.pitch_m = plant.ballscrew_pitch_m;
    spec.segments = plant.ballscrew_segments;
    spec.forward_n = plant.ballscrew_forward_n;
    spec.backward_n = plant.ballscrew_backward_n;
    spec.ripple = plant.ballscrew_ripple;
    return ballscrew_profile(spec);
  }
  return load_profile_csv(plant.profile);
}
}  // namespace

ProfileSet plant_profile(const PlantParams& plant, unsigned axis, bool shifted) {
  const ProfileSet p = unshifted_profile(plant, axis);
  return shifted ? shifted_by(p, plant.profile_shift_m) : p;
}

ProfileSet controller_profile(const Params& params, unsigned axis) {
  if (params.controller.profile == "plant") return plant_profile(params.plant, axis, false);
  return load_profile_csv(params.controller.profile);
}

}  // namespace tribo
