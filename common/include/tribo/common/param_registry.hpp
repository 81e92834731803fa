#pragma once
// The machinery of the parameter registry (the registry itself is composed in params/: tribo/params/params.hpp).
// Each module lists its parameters beside the members they set: a config struct S says, in `static
// param::Section<S> params()`, each member's key, unit, range or choices and meaning, and the member's own
// initialiser is its default. A struct made of such structs composes theirs (Section::with), and the registry
// reads YAML files and `--set key=value` overrides onto the whole, prints the table of `tribo params` and writes
// the YAML a run records. Setup only: everything here may allocate and throws std::invalid_argument with what to
// fix.
//
// A choice is an enum, never a string past the parser: beside the enum, `choice_names(E)` (found by
// argument-dependent lookup) lists its names in the order of its enumerators 0, 1, ...:
//   enum class Role { active, standby };
//   constexpr std::array<const char*, 2> choice_names(Role) { return {"active", "standby"}; }
#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <initializer_list>
#include <iosfwd>
#include <string>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

namespace tribo::param {

// RT-safe.
template <typename E>
constexpr const char* choice_name(E value) noexcept {
  const auto names = choice_names(E{});
  const auto i = static_cast<std::size_t>(value);
  return i < names.size() ? names[i] : "?";
}

// A switch.
enum class OnOff { off, on };
constexpr std::array<const char*, 2> choice_names(OnOff) { return {"off", "on"}; }

// A choice member, its enum erased: read and written as the index of its name.
struct ChoiceField {
  void* member;
  std::size_t (*get)(const void* member);
  void (*set)(void* member, std::size_t index);
  std::vector<const char*> names;
};

using Field = std::variant<double*, int*, std::uint64_t*, std::string*, ChoiceField>;

struct Spec {
  std::string key;       // "section.name" once composed into the registry
  const char* unit;
  double min;            // numbers: the valid range
  double max;
  bool text;             // a text or a choice parameter
  std::string choices;   // a choice's names, "a|b|c"; "" for free text and numbers
  const char* meaning;
  std::function<Field(void*)> field;  // the member, in the struct at this address
};

// The parameters of a struct S.
template <typename S>
struct Section {
  std::vector<Spec> specs;

  Section() = default;
  Section(std::initializer_list<Spec> list) : specs(list) {}

  Section& add(Spec spec) {
    specs.push_back(std::move(spec));
    return *this;
  }
  // Adds the parameters of S's member struct `part` (keys prefixed by `prefix`).
  template <typename P>
  Section& with(P S::*part, const Section<P>& inner, const std::string& prefix = "") {
    for (const Spec& s : inner.specs) {
      Spec outer = s;
      outer.key = prefix + s.key;
      outer.field = [part, f = s.field](void* whole) { return f(&(static_cast<S*>(whole)->*part)); };
      specs.push_back(std::move(outer));
    }
    return *this;
  }
};

// A member of S's base B as S's own, for a section that lists its base's parameters among its own:
//   param::number(param::inherited<P>(&P::mass_kg), "mass_kg", ...)
template <typename S, typename B, typename T>
constexpr T S::*inherited(T B::*member) noexcept {
  static_assert(std::is_base_of_v<B, S>, "inherited: S derives from the member's struct");
  return member;
}

// A number: a double, int or std::uint64_t member.
template <typename S, typename T>
Spec number(T S::*member, const char* name, const char* unit, double min, double max, const char* meaning) {
  static_assert(std::is_same_v<T, double> || std::is_same_v<T, int> || std::is_same_v<T, std::uint64_t>,
                "a number parameter is a double, int or std::uint64_t member");
  return Spec{name, unit, min, max, false, "", meaning,
              [member](void* s) -> Field { return &(static_cast<S*>(s)->*member); }};
}

// Free text (a path, an address).
template <typename S>
Spec text(std::string S::*member, const char* name, const char* meaning) {
  return Spec{name, "", 0.0, 0.0, true, "", meaning,
              [member](void* s) -> Field { return &(static_cast<S*>(s)->*member); }};
}

// One of an enum's names.
template <typename S, typename E>
Spec choice(E S::*member, const char* name, const char* meaning) {
  static_assert(std::is_enum_v<E>, "a choice parameter is an enum member");
  std::string names;
  for (const char* n : choice_names(E{})) names += (names.empty() ? "" : "|") + std::string(n);
  return Spec{name, "", 0.0, 0.0, true, names, meaning, [member](void* s) -> Field {
                const auto all = choice_names(E{});
                return ChoiceField{&(static_cast<S*>(s)->*member),
                                   [](const void* m) { return static_cast<std::size_t>(*static_cast<const E*>(m)); },
                                   [](void* m, std::size_t i) { *static_cast<E*>(m) = static_cast<E>(i); },
                                   std::vector<const char*>(all.begin(), all.end())};
              }};
}

namespace detail {
void check_keys(const std::vector<Spec>& specs);
void parse_yaml(const std::vector<Spec>& specs, const std::string& text, const std::string& source, void* root);
void set(const std::vector<Spec>& specs, const std::string& assignment, void* root);
void print_table(const std::vector<Spec>& specs, void* defaults, std::ostream& out);
std::string to_yaml(const std::vector<Spec>& specs, void* root);
}  // namespace detail

// The registry of a parameters struct R, from its section: keys "section.name", each once.
template <typename R>
class Registry {
 public:
  // Throws std::logic_error if a key is given twice or is not "section.name".
  explicit Registry(Section<R> section) : specs_(std::move(section.specs)) { detail::check_keys(specs_); }

  // Overlays YAML text (nested maps, keys as in the table; source names it in errors) onto r.
  void parse_yaml(const std::string& text, const std::string& source, R& r) const {
    detail::parse_yaml(specs_, text, source, &r);
  }
  // Applies one "section.key=value".
  void set(const std::string& assignment, R& r) const { detail::set(specs_, assignment, &r); }
  // The table: key, default, unit, range, meaning (`tribo params`, docs/parameters.md).
  void print_table(std::ostream& out) const {
    R defaults;
    detail::print_table(specs_, &defaults, out);
  }
  // r as YAML that parse_yaml reads back.
  std::string to_yaml(const R& r) const {
    R copy = r;
    return detail::to_yaml(specs_, &copy);
  }
  const std::vector<Spec>& specs() const noexcept { return specs_; }

 private:
  std::vector<Spec> specs_;
};

}  // namespace tribo::param
