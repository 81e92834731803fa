#include "tribo/common/vocabulary.hpp"

#include <cstddef>
#include <utility>

namespace tribo {

std::optional<Scheme> scheme_from_name(std::string_view name) noexcept {
  const auto names = choice_names(Scheme{});
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (name == names[i]) return static_cast<Scheme>(i);
  }
  return std::nullopt;
}

const char* scheme_name(Scheme scheme) noexcept {
  const auto names = choice_names(Scheme{});
  const auto i = static_cast<std::size_t>(scheme);
  return i < names.size() ? names[i] : "unknown";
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
