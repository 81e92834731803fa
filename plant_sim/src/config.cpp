#include "tribo/plant/config.hpp"

namespace tribo::plant {

EmulatorConfig emulator_config_from(const Params& p) {
  EmulatorConfig c;
  c.table = TableParams{p.plant.mass_kg, p.plant.c, p.plant.static_ratio};
  c.period_s = p.rt.period_s;
  c.guard.force_limit_n = p.plant.force_limit_n;
  c.guard.latch_faults = p.plant.latch_faults == "on";
  return c;
}

}  // namespace tribo::plant
