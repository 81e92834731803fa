#pragma once
// One entry of the parameter registry (params.hpp): its key, unit, range or choices, meaning, and the member of
// Params it sets, with that member's real type. Each section's entries are in their own file here
// (plant.cpp, controller.cpp, drive.cpp, reference.cpp, rt.cpp, run.cpp); params.cpp reads, checks and prints them.
//
// The key is the section and the member's name ("controller.k" is Params::controller.k), so a key cannot name
// another member; the field's type is the member's (a number entry of a text member, or the reverse, does not
// compile), so nothing is written through a cast.
#include <cstdint>
#include <string>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

#include "tribo/common/params.hpp"

namespace tribo::param_specs {

using Field = std::variant<double*, int*, std::uint64_t*, std::string*>;

struct ParamSpec {
  const char* key;
  const char* unit;
  double min;
  double max;
  const char* choices;  // text: the allowed values, "a|b|c"; "" = free text
  const char* meaning;
  Field (*field)(Params&);
  bool text() const { return choices != nullptr; }
};

// The member `Member` of the section `Section` of a Params.
template <auto Section, auto Member>
Field member(Params& p) {
  return &((p.*Section).*Member);
}

template <auto Section, auto Member>
ParamSpec number(const char* key, const char* unit, double min, double max, const char* meaning) {
  using T = std::remove_reference_t<decltype(std::declval<Params&>().*Section.*Member)>;
  static_assert(std::is_arithmetic_v<T>, "a number parameter needs a numeric member");
  return ParamSpec{key, unit, min, max, nullptr, meaning, &member<Section, Member>};
}

template <auto Section, auto Member>
ParamSpec text(const char* key, const char* choices, const char* meaning) {
  using T = std::remove_reference_t<decltype(std::declval<Params&>().*Section.*Member)>;
  static_assert(std::is_same_v<T, std::string>, "a text parameter needs a string member");
  return ParamSpec{key, "", 0.0, 0.0, choices, meaning, &member<Section, Member>};
}

// TRIBO_NUMBER(section, member, unit, min, max, meaning) and TRIBO_TEXT(section, member, choices, meaning): the
// entry of Params::section.member, under the key "section.member".
#define TRIBO_NUMBER(section, name, ...) \
  number<&Params::section, &decltype(Params::section)::name>(#section "." #name, __VA_ARGS__)
#define TRIBO_TEXT(section, name, ...) \
  text<&Params::section, &decltype(Params::section)::name>(#section "." #name, __VA_ARGS__)

std::vector<ParamSpec> plant_params();
std::vector<ParamSpec> controller_params();
std::vector<ParamSpec> drive_params();
std::vector<ParamSpec> reference_params();
std::vector<ParamSpec> rt_params();
std::vector<ParamSpec> run_params();

}  // namespace tribo::param_specs
