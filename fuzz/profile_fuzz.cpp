// libFuzzer target: the profile file parser (docs/usage.md, "Profile files"). Any input either parses into a valid
// profile or is refused with std::invalid_argument; anything else (a crash, another exception, a profile that
// breaks its own invariants) is a bug.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <stdexcept>
#include <string>

#include "tribo/common/profile.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  try {
    const tribo::ProfileSet p = tribo::parse_profile_csv(in, "fuzz");
    for (const tribo::FrictionProfile* f : {&p.forward, &p.backward}) {
      if (!(f->period_m() > 0.0) || f->values_n().empty()) std::abort();
      for (double v : f->values_n()) {
        if (!(v > 0.0) || !std::isfinite(v)) std::abort();
      }
      // Lookups anywhere stay in the table.
      for (double x : {-1e9, -1.0, 0.0, 0.5, 1e9}) {
        if (!(f->at(x) > 0.0)) std::abort();
      }
    }
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
