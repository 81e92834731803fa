// libFuzzer target: the configuration parser (YAML overlay and validation). Any input either gives parameters
// that pass validate() or is refused with std::invalid_argument.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "tribo/params/params.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  tribo::Params p;
  try {
    tribo::parse_params_yaml(std::string(reinterpret_cast<const char*>(data), size), "fuzz", p);
    tribo::validate(p);
    (void)tribo::params_to_yaml(p);
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
