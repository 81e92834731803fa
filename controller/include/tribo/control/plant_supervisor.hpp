#pragma once
// Whether the controller may drive an axis's plant: the controller's half of "nothing moves the table that should
// not". It watches the plant's samples (who wrote them, their sequence and sample times, how fresh they are) and
// the loss reports of the DDS deadline, and decides, sample by sample, between driving the plant and the safe
// action (zero force, enable = false).
//
//   waiting --(consistent samples; start = auto, or an enable)--> active
//   active  --(loss, another plant, a jump, an operator disable)--> latched          (plant_loss = latch)
//   active  --(loss)--> waiting; the same writer's next sample in sequence resumes      (plant_loss = resume)
//   active  --(a jump of the same writer)--> active, the fault noted                     (plant_loss = resume)
//   active  --(trip: the node found the axis outside its envelope, or another writer driving it)--> latched
//   latched --(an operator enable, once the samples are consistent and the axis is inside its envelope)--> active
//
// A sample is consistent with the previous one when it comes from the same writer, its sequence is the next one,
// its sample time advanced by less than loss_periods periods and it arrived within loss_periods periods of the
// previous one. A different plant (another writer) always needs an operator enable. Pure and single-threaded:
// the node feeds it from the cycle.
#include <array>
#include <cstdint>
#include <string>

#include "tribo/common/param_registry.hpp"
#include "tribo/common/vocabulary.hpp"

namespace tribo::control {

// The fault bits (kFault*) and fault_names() are the shared vocabulary (common/vocabulary.hpp).
using tribo::fault_names;
using tribo::kEnvelopeFaults;
using tribo::kFaultFollowingError;
using tribo::kFaultForeignWriter;
using tribo::kFaultObserver;
using tribo::kFaultOperator;
using tribo::kFaultPlantChanged;
using tribo::kFaultPlantGap;
using tribo::kFaultPlantLost;
using tribo::kFaultSpeed;
using tribo::kFaultTravel;

enum class LinkState { waiting, active, latched };

// controller.start: drive the first plant without an operator enable (auto), or only after one.
enum class Start { automatic, enable };
constexpr std::array<const char*, 2> choice_names(Start) { return {"auto", "enable"}; }
// controller.plant_loss: after a loss, wait for an enable (latch), or drive the same writer again once consistent.
enum class PlantLoss { latch, resume };
constexpr std::array<const char*, 2> choice_names(PlantLoss) { return {"latch", "resume"}; }

struct SupervisorConfig {
  double period_s = 0.001;              // rt.period_s
  int loss_periods = kWatchdogPeriods;  // no sample for this many periods: the plant is lost (the plant watchdog)
  int consistent_samples = 20;          // consecutive consistent samples before a plant may be driven
  Start start = Start::automatic;
  PlantLoss plant_loss = PlantLoss::latch;

  bool auto_start() const noexcept { return start == Start::automatic; }
  bool resume_same_plant() const noexcept { return plant_loss == PlantLoss::resume; }

  static param::Section<SupervisorConfig> param_specs() {
    using S = SupervisorConfig;
    return {
        param::choice(&S::start, "start",
            "auto: drive the first plant once its samples are consistent; enable: only after `tribo enable "
            "controller`"),
        param::choice(&S::plant_loss, "plant_loss",
            "after no plant state for 3 periods: latch zero force until `tribo enable controller`, or drive the "
            "same plant again from its next sample in sequence (a different plant always needs an enable)"),
        param::number(&S::consistent_samples, "consistent_samples", "1", 1, 100000,
            "consecutive consistent plant samples (same writer, next seq, fresh) before the plant may be driven"),
    };
  }
};

enum class EnableResult { enabled, already_active, not_ready, outside_envelope };

class PlantSupervisor {
 public:
  explicit PlantSupervisor(const SupervisorConfig& config) noexcept
      : config_(config), operator_hold_(!config.auto_start()) {}

  struct Decision {
    bool drive = false;        // the controller may send this sample's command with enable = true
    bool started = false;      // the first sample driven after not driving: re-prime, slew bumplessly
    bool new_plant = false;    // this sample came from a writer other than the last one driven
  };

  // RT-safe. This axis of one MachineState: who wrote it (a stable id of the DDS writer), its seq and sample time
  // (plant clock), and when it arrived (controller clock).
  Decision on_sample(std::uint64_t source, std::uint64_t seq, std::int64_t sample_time_ns,
                     std::int64_t arrival_ns) noexcept;
  // RT-safe. The deadline reported that no sample came for loss_periods periods.
  void on_loss() noexcept { fault(kFaultPlantLost); }
  // RT-safe. An operator's enable (refused while the axis is outside its envelope: inside_envelope false) /
  // disable.
  EnableResult enable(bool inside_envelope = true) noexcept;
  void disable() noexcept { fault(kFaultOperator); }
  // RT-safe. The node stops a driven axis for a reason of its own (kEnvelopeFaults, kFaultObserver,
  // kFaultForeignWriter): latched until an enable, whatever plant_loss says.
  void trip(std::uint32_t why) noexcept {
    faults_ |= why;
    state_ = LinkState::latched;
    operator_hold_ = true;
  }

  LinkState state() const noexcept { return state_; }
  std::uint32_t faults() const noexcept { return faults_; }
  std::uint32_t consistent_run() const noexcept { return run_; }
  bool ready() const noexcept { return run_ >= static_cast<std::uint32_t>(config_.consistent_samples); }

 private:
  void fault(std::uint32_t why) noexcept;

  SupervisorConfig config_;
  LinkState state_ = LinkState::waiting;
  std::uint32_t faults_ = 0;
  std::uint32_t run_ = 0;              // consecutive consistent samples
  bool have_last_ = false;
  bool operator_hold_ = false;         // waiting only for an enable (latched, or start = enable)
  std::uint64_t last_source_ = 0;
  std::uint64_t driven_source_ = 0;    // writer last driven
  bool driven_ever_ = false;
  std::uint64_t last_seq_ = 0;
  std::int64_t last_sample_ns_ = 0;
  std::int64_t last_arrival_ns_ = 0;
};

}  // namespace tribo::control
