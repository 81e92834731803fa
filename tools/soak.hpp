#pragma once
// `tribo soak --duration S`: a chaos soak of the whole system on this host. It runs a monitor, an active
// controller, a hot standby and the plant emulator (realtime clock), and every 20-60 s does one fault to one of
// them at random: kill -9 and a restart, SIGSTOP for 50-500 ms, or a clean restart (SIGTERM, then start again). A
// restarted controller waits for the operator (controller.start = enable), a stall of the same plant is resumed
// (controller.plant_loss = resume, unless --set says otherwise), and after every fault the soak acts as
// the operator would: `tribo enable controller` and `tribo enable plant`. At the end it reads every record the
// monitors wrote and reports each fault (how many periods it took to detect, when the loop drove again after the
// enable), the rows recorded and lost while a monitor ran, the largest excursion outside the motion envelope, and
// whether any recorded value was not finite (soak.json and a table).
#include <cstdint>
#include <string>
#include <vector>

namespace tribo::soak {

struct SoakOptions {
  double duration_s = 3600.0;
  double min_gap_s = 20.0;  // between faults, a uniform draw in [min, max]
  double max_gap_s = 60.0;
  std::uint64_t seed = 1;
  std::string out_dir = "runs/soak";
  std::vector<std::string> configs;  // --config for every process
  std::vector<std::string> sets;     // --set for every process
};

// Returns 0 when every check held (every fault detected, every recovery after its enable, nothing outside the
// envelope, nothing non-finite, no row lost while a monitor ran), 1 otherwise.
int run_soak(const SoakOptions& options);

}  // namespace tribo::soak
