#include "tribo/common/vocabulary.hpp"

#include <utility>

namespace tribo {

std::optional<Scheme> scheme_from_name(std::string_view name) noexcept {
  for (Scheme s : {Scheme::none, Scheme::constant, Scheme::position, Scheme::asymmetric}) {
    if (name == scheme_name(s)) return s;
  }
  return std::nullopt;
}

const char* scheme_name(Scheme scheme) noexcept {
  switch (scheme) {
    case Scheme::none: return "none";
    case Scheme::constant: return "constant";
    case Scheme::position: return "position";
    case Scheme::asymmetric: return "asymmetric";
  }
  return "unknown";
}

std::string fault_names(std::uint32_t f) {
  const std::pair<std::uint32_t, const char*> names[] = {
      {kFaultPlantLost, "plant lost"}, {kFaultPlantChanged, "another plant"}, {kFaultPlantGap, "samples jumped"},
      {kFaultOperator, "operator disable"}, {kFaultFollowingError, "following error"},
      {kFaultTravel, "soft travel limit"}, {kFaultSpeed, "speed limit"},
      {kFaultObserver, "observer state not finite"}, {kFaultForeignWriter, "another writer drove the plant"}};
  std::string out;
  for (const auto& [bit, name] : names) {
    if (f & bit) out += std::string(out.empty() ? "" : ", ") + name;
  }
  return out.empty() ? "no fault" : out;
}

}  // namespace tribo
