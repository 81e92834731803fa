#include "tribo/common/param_registry.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <map>
#include <ostream>
#include <set>
#include <sstream>
#include <stdexcept>

namespace tribo::param::detail {
namespace {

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
std::string nearest_keys(const std::vector<Spec>& specs, const std::string& key) {
  const std::string section = key.substr(0, key.find('.'));
  const std::string name = key.find('.') == std::string::npos ? key : key.substr(key.find('.') + 1);
  std::vector<std::pair<std::size_t, std::string>> ranked;
  for (const auto& s : specs) {
    const std::string& k = s.key;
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

const Spec& find_spec(const std::vector<Spec>& specs, const std::string& key) {
  for (const auto& s : specs) {
    if (key == s.key) return s;
  }
  throw std::invalid_argument("unknown parameter '" + key + "': did you mean " + nearest_keys(specs, key) +
                              "? (`tribo params` lists them all)");
}

void assign(const Spec& spec, const std::string& text, void* root, const std::string& where) {
  const std::string prefix = where + spec.key + ": ";
  Field field = spec.field(root);
  if (auto* choice = std::get_if<ChoiceField>(&field)) {
    for (std::size_t i = 0; i < choice->names.size(); ++i) {
      if (text == choice->names[i]) {
        choice->set(choice->member, i);
        return;
      }
    }
    throw std::invalid_argument(prefix + "'" + text + "' is not one of " + spec.choices);
  }
  if (auto* s = std::get_if<std::string*>(&field)) {
    **s = text;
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
      [&](auto& f) {
        using F = std::decay_t<decltype(f)>;
        if constexpr (std::is_same_v<F, double*>) {
          *f = value;
        } else if constexpr (std::is_same_v<F, int*> || std::is_same_v<F, std::uint64_t*>) {
          using T = std::remove_pointer_t<F>;
          if (value != std::floor(value)) throw std::invalid_argument(prefix + "'" + text + "' must be a whole number");
          // All digits: exact (a double holds integers exactly only up to 2^53); otherwise ("1e3") the whole,
          // in-range value checked above.
          if constexpr (std::is_same_v<T, std::uint64_t>) {
            *f = text.find_first_not_of("0123456789") == std::string::npos ? std::stoull(text)
                                                                            : static_cast<std::uint64_t>(value);
          } else {
            *f = static_cast<T>(value);
          }
        }
      },
      field);
}

void overlay(const std::vector<Spec>& specs, const YAML::Node& node, const std::string& prefix, void* root,
             const std::string& path) {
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
      overlay(specs, kv.second, key, root, path);
    } else if (kv.second.IsScalar()) {
      const std::string where = path + ":" + std::to_string(kv.second.Mark().line + 1) + ": ";
      try {
        assign(find_spec(specs, key), kv.second.as<std::string>(), root, where);
      } catch (const std::invalid_argument& e) {
        const std::string msg = e.what();
        throw std::invalid_argument(msg.rfind(where, 0) == 0 ? msg : where + msg);
      }
    } else {
      throw std::invalid_argument(path + ": '" + key + "' must be a single value");
    }
  }
}

std::string current_value(const Spec& spec, void* root) {
  std::ostringstream os;
  os << std::setprecision(12);
  Field field = spec.field(root);
  std::visit(
      [&](auto& f) {
        using F = std::decay_t<decltype(f)>;
        if constexpr (std::is_same_v<F, ChoiceField>) {
          const std::size_t i = f.get(f.member);
          os << '"' << (i < f.names.size() ? f.names[i] : "?") << '"';
        } else if constexpr (std::is_same_v<F, std::string*>) {
          os << '"' << *f << '"';
        } else {
          os << *f;
        }
      },
      field);
  return os.str();
}

}  // namespace

void check_keys(const std::vector<Spec>& specs) {
  std::set<std::string> keys;
  std::set<std::string> sections;  // each section's keys in one run (to_yaml writes a section's map once)
  std::string section;
  for (const auto& s : specs) {
    const auto dot = s.key.find('.');
    if (dot == std::string::npos || dot == 0 || dot + 1 == s.key.size() || s.key.find('.', dot + 1) != std::string::npos) {
      throw std::logic_error("parameter key '" + s.key + "' is not section.name");
    }
    if (!keys.insert(s.key).second) throw std::logic_error("parameter key '" + s.key + "' is registered twice");
    if (s.key.substr(0, dot) != section) {
      section = s.key.substr(0, dot);
      if (!sections.insert(section).second) {
        throw std::logic_error("parameter key '" + s.key + "' is apart from the rest of its section");
      }
    }
  }
}

void parse_yaml(const std::vector<Spec>& specs, const std::string& text, const std::string& source, void* root) {
  YAML::Node node;
  try {
    node = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument("configuration file '" + source + "': " + e.what());
  }
  if (node.IsNull()) return;
  overlay(specs, node, "", root, source);
}

void set(const std::vector<Spec>& specs, const std::string& assignment, void* root) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw std::invalid_argument("--set expects key=value, got '" + assignment + "'");
  }
  assign(find_spec(specs, assignment.substr(0, eq)), assignment.substr(eq + 1), root, "--set ");
}

void print_table(const std::vector<Spec>& specs, void* defaults, std::ostream& out) {
  out << "| key | default | unit | range | meaning |\n|---|---|---|---|---|\n";
  // Markdown: a '|' inside a cell must be escaped.
  auto cell = [](std::string text) {
    for (std::size_t i = text.find('|'); i != std::string::npos; i = text.find('|', i + 2)) text.replace(i, 1, "\\|");
    return text;
  };
  for (const auto& s : specs) {
    std::ostringstream range;
    if (s.text) {
      range << (s.choices.empty() ? "text" : s.choices);
    } else {
      range << s.min << " .. " << s.max;
    }
    out << "| " << s.key << " | " << cell(current_value(s, defaults)) << " | " << s.unit << " | " << cell(range.str())
        << " | " << cell(s.meaning) << " |\n";
  }
}

std::string to_yaml(const std::vector<Spec>& specs, void* root) {
  std::ostringstream out;
  std::string section;
  for (const auto& s : specs) {
    const auto dot = s.key.find('.');
    if (s.key.substr(0, dot) != section) {
      section = s.key.substr(0, dot);
      out << section << ":\n";
    }
    out << "  " << s.key.substr(dot + 1) << ": " << current_value(s, root) << "\n";
  }
  return out.str();
}

}  // namespace tribo::param::detail
