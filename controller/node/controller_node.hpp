#pragma once
// tribo-controller's node: the control core on DDS (apps/controller_main.cpp has the whole picture). The cycle's half
// is controller_cycle.cpp (RT), the helper thread's controller_helper.cpp (non-RT). Every member past setup
// belongs to one thread's side (CycleSide, WatchdogSide, HelperSide) or to the Link between them: the real-time
// boundary is a type boundary.
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/core/condition/WaitSet.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "tribo/common/alloc_counter.hpp"
#include "tribo/common/liveness.hpp"
#include "tribo/common/resources.hpp"
#include "tribo/common/signals.hpp"
#include "tribo/common/spsc_queue.hpp"
#include "tribo/common/status_row.hpp"
#include "tribo/common/time.hpp"
#include "tribo/control/axis_session.hpp"
#include "tribo/control/envelope.hpp"
#include "tribo/control/params.hpp"
#include "tribo/control/trajectory.hpp"
#include "tribo/dds/announced.hpp"
#include "tribo/dds/node.hpp"
#include "tribo/dds/participant.hpp"
#include "tribo/dds/requests.hpp"
#include "tribo/dds/service.hpp"
#include "tribo/dds/status.hpp"
#include "tribo/dds/topics.hpp"

namespace tribo::controller_node {
namespace fdds = eprosima::fastdds::dds;
using namespace tribo;

// The status helper thread wakes this often: about one full batch (TRIBO_STATUS_BATCH cycles) per wake at 1 kHz.
constexpr int kStatusPeriodMs = 15;
// Ownership strength of the commands by controller.role: the plant applies the strongest live writer's.
constexpr int kActiveStrength = 100;
constexpr int kStandbyStrength = 50;

static_assert(control::kFaultPlantLost == msg::CONTROLLER_FAULT_PLANT_LOST &&
              control::kFaultPlantChanged == msg::CONTROLLER_FAULT_PLANT_CHANGED &&
              control::kFaultPlantGap == msg::CONTROLLER_FAULT_PLANT_GAP &&
              control::kFaultOperator == msg::CONTROLLER_FAULT_OPERATOR &&
              control::kFaultFollowingError == msg::CONTROLLER_FAULT_FOLLOWING_ERROR &&
              control::kFaultTravel == msg::CONTROLLER_FAULT_TRAVEL && control::kFaultSpeed == msg::CONTROLLER_FAULT_SPEED &&
              control::kFaultObserver == msg::CONTROLLER_FAULT_OBSERVER &&
              control::kFaultForeignWriter == msg::CONTROLLER_FAULT_FOREIGN_WRITER,
              "control/plant_supervisor.hpp and idl/tribo.idl disagree on a fault bit");

// A scheme/gain change on its way from the request listener (a Fast DDS thread) to the cycle, and, with its
// revision, from the cycle (which applied it) to the helper thread (which publishes it).
struct TuningChange {
  std::uint32_t axis = 0;
  control::Tuning tuning;
  std::uint64_t revision = 0;
};

// Another writer's commands applied for this many consecutive samples while this controller drives: it faults. A
// takeover of ours (after a start, or a standby's commands applied while we stalled) ends within a sample or two,
// because the plant applies the strongest live writer's command as soon as ours arrives again.
using control::kForeignSamples;

// Why the cycle stopped an axis, for the helper thread's log.
struct TripEvent {
  std::uint32_t axis;
  std::uint32_t fault;   // control::kFault*
  double value, limit;   // of the envelope check (control::EnvelopeCheck)
  double position_m, velocity_mps, setpoint_m;
  std::uint64_t writer;  // kFaultForeignWriter: the writer whose commands the plant applied
  std::uint64_t state_seq;
};

// Everything one axis keeps between cycles. The atomics are shared with the plant watchdog and the helper
// thread; the rest belongs to the cycle.
struct Axis {
  Axis(unsigned id, const control::AxisConfig& config, const ProfileSet& model,
       const control::SupervisorConfig& supervision, const control::EnvelopeLimits& limits,
       const control::Trajectory& reference, const control::SessionConfig& policy)
      : session(id, config, model, supervision, limits, reference, policy) {}
  control::AxisSession session;       // supervisor, envelope, core and the policy between them
  std::atomic<bool> driving{false};
  std::atomic<bool> loss_pending{false};
  std::atomic<std::int64_t> loss_silence_ns{-1};   // for the log: how long the plant was silent when detected
  std::atomic<std::int64_t> origin_out_ns{0};      // origin_ns, for the published configuration
  std::atomic<std::int64_t> origin_in_ns{0};       // the active controller's origin, for a standby
  std::atomic<double> c_hat_in{std::numeric_limits<double>::quiet_NaN()};  // the active controller's c^, for a standby
  std::atomic<ControllerState> link{ControllerState::waiting};  // for the log: the state of the last cycle
  std::atomic<std::uint32_t> faults{0};
  std::atomic<std::int32_t> enable_result{-1};     // for the log: control::EnableResult of the last enable
  std::atomic<std::uint32_t> refused_fault{0};     // for the log: why the last enable was refused (an envelope bit)
  std::atomic<double> refused_value{0.0};
  std::atomic<double> refused_limit{0.0};
};

// Configuration requests (tribo configure) arrive in a Fast DDS thread, which may be the receive thread that runs
// the cycle: the listener only copies into a lock-free queue (operator requests: tribo/dds/requests.hpp).
class ConfigInbox : public fdds::DataReaderListener {
 public:
  // machine: run.machine; a request for another machine's controller is not for this one.
  explicit ConfigInbox(std::uint32_t machine) : machine_(machine) {}
  // RT-safe: copies into the queue; the helper thread validates and logs.
  void on_data_available(fdds::DataReader* reader) override {
    while (reader->take_next_sample(&request_, &info_) == ReturnCode_t::RETCODE_OK) {
      if (!info_.valid_data || request_.machine() != machine_) continue;
      TuningChange c;
      c.axis = request_.axis();
      c.tuning.scheme = tribo::dds::from_msg(request_.scheme());
      c.tuning.gains = control::PdGains{request_.kp_n_per_m(), request_.kd_n_s_per_m()};
      c.tuning.k = request_.observer_k();
      c.tuning.mu = request_.observer_mu();
      if (!raw.push(c)) dropped.fetch_add(1, std::memory_order_relaxed);
    }
  }
  SpscQueue<TuningChange, 64> raw;
  std::atomic<std::uint64_t> dropped{0};

 private:
  std::uint32_t machine_;
  msg::ControllerConfig request_;
  fdds::SampleInfo info_;
};

// What the node takes of the run's parameters (apps/controller_main.cpp reads them from the registry).
struct NodeConfig {
  control::ControllerParams controller;
  control::Trajectory reference;
  double period_s = 0.001;         // rt.period_s
  std::uint32_t machine = 0;       // run.machine
  std::vector<ProfileSet> models;  // each axis's model profile (run.axes of them)
};

class ControllerNode : public fdds::DataReaderListener {
 public:
  // Setup: one control core and supervisor per axis, each with its axis's model profile.
  ControllerNode(const NodeConfig& config, tribo::dds::RequestInbox& requests)
      : config_(config), base_config_(config.controller.axis_config(config.period_s)), requests_(requests),
        standby_(config.controller.session.standby()), machine_(config.machine), period_ns_(s_to_ns(config.period_s)),
        link_(period_ns_) {
    const control::SupervisorConfig supervision = config.controller.supervisor_config(config.period_s);
    for (std::size_t a = 0; a < config.models.size(); ++a) {
      const auto id = static_cast<unsigned>(a);
      axes_.push_back(std::make_unique<Axis>(id, base_config_, config.models[a], supervision,
                                             config.controller.envelope, config.reference, config.controller.session));
      helper_.published_tuning.push_back(axes_.back()->session.core().tuning());
    }
    for (msg::MachineCommand* c : {&cycle_.command, &watchdog_.safe_command}) {
      c->machine(machine_);
      c->axes().resize(axes_.size());  // zero force, disabled
    }
    cycle_.state.axes().reserve(TRIBO_MAX_AXES);  // deserializing a state never allocates
  }

  // Setup: sets the command writer's ownership strength, registers the machine's instance and announces every axis
  // disabled (zero force, seq 0). The first write of an instance allocates its history slot inside Fast DDS;
  // doing it here keeps that out of the cycle.
  void attach(fdds::DataWriter* command_writer) {
    command_writer_ = command_writer;
    fdds::DataWriterQos qos;
    command_writer_->get_qos(qos);
    qos.ownership_strength().value = standby_ ? kStandbyStrength : kActiveStrength;
    if (command_writer_->set_qos(qos) != ReturnCode_t::RETCODE_OK) {
      throw std::runtime_error("cannot set the command writer's ownership strength: check config/qos.xml");
    }
    own_id_ = tribo::dds::writer_id(command_writer_->get_instance_handle());
    for (auto& a : axes_) a->session.set_own_id(own_id_);
    command_writer_->register_instance(&cycle_.command);
    command_writer_->write(&cycle_.command);
  }

  // RT: runs in the Fast DDS receive thread for every MachineState.
  // RT-safe: no allocation (fixed-size types, preallocated history), no locks of ours, no logging; the only
  // syscalls are clock reads and the DDS write.
  void on_data_available(fdds::DataReader* reader) override;

  // RT: the plant watchdog thread (SCHED_FIFO, promoted with the cycle's threads). RT-safe: no allocation, no
  // lock; syscalls: clock reads, clock_nanosleep, the DDS write of a safe command. It sleeps until the newest
  // MachineState is link_.deadline_ns (3 periods) old, so with samples arriving it wakes about every 2 periods. It
  // replaces the MachineState deadline QoS, whose timer Fast DDS restarts at every sample by waking its
  // event thread on the cycle's CPU (docs/timing.md: a quarter of the loop's median latency).
  void watchdog_loop();

  // RT-safe (the plant watchdog). A deadline passed without a MachineState: every axis that was driven is lost
  // when the machine has been silent for more than a period; the output of every axis goes to zero now (one safe
  // command), and the cycle latches the lost axes when (if) samples come again.
  void on_silence(std::int64_t now);

  // Non-RT helper thread: drains the status queues into batches of whole ticks for the reliable status writer,
  // validates configuration requests, republishes the configuration when it changed, and logs what the cycle
  // decided.
  void status_loop(fdds::DataWriter* writer, fdds::DataWriter* config_writer, ConfigInbox& configs);

  // Setup, or the helper thread: the configuration of an axis as published (latched, so a late monitor learns it).
  // The tuning is the copy the cycle handed over (helper_.published_tuning); the rest of the configuration never changes
  // after setup.
  void publish_config(fdds::DataWriter* writer, unsigned axis, std::uint64_t revision);

  std::uint32_t machine() const noexcept { return machine_; }
  // Non-RT (the configuration reader's listener): a standby follows the active controller's reference.
  void follow_origin(unsigned axis, std::int64_t origin_ns) {
    if (standby_ && axis < axes_.size() && origin_ns != 0) {
      axes_[axis]->origin_in_ns.store(origin_ns, std::memory_order_relaxed);
    }
  }
  // Non-RT or RT-safe (the status reader's listener): a standby keeps its observers where the active one's are,
  // from the newest tick of the batch (its rows are the batch's last).
  void follow_status(const msg::ControllerStatusBatch& b) {
    if (!standby_ || b.machine() != machine_ || b.ticks().empty()) return;
    const msg::ControllerTick& last = b.ticks().back();
    if (last.controller_id() == own_id_ || last.axis_count() > b.axes().size()) return;
    for (std::size_t i = b.axes().size() - last.axis_count(); i < b.axes().size(); ++i) {
      const msg::AxisStatus& row = b.axes()[i];
      if (row.axis() < axes_.size()) axes_[row.axis()]->c_hat_in.store(row.c_hat(), std::memory_order_relaxed);
    }
  }
  bool standby() const { return standby_; }
  // Setup: how the helper names a writer in the log (Participant::describe_writer).
  void set_writer_names(std::function<std::string(std::uint64_t)> describe) { helper_.describe_writer = std::move(describe); }
  // Setup: what each command writer announced (Participant::announced_writers()), to tell our peers (this machine's
  // other controller) from foreign writers.
  void trust(const tribo::dds::AnnouncedWriters& announced) { announced_ = &announced; }

  std::uint64_t cycles() const { return link_.cycles.load(std::memory_order_relaxed); }
  // Whether any plant state reached the cycle (answered, refused or of another machine).
  bool heard_a_plant() const {
    return cycles() > 0 || link_.states_refused.load(std::memory_order_relaxed) > 0 ||
           link_.other_machine.load(std::memory_order_relaxed) > 0;
  }
  // The plant watchdog beats it, the cycle marks when it is inside: what systemd's watchdog is fed on.
  CycleLiveness& liveness() { return liveness_; }
  std::uint64_t deadline_misses() const { return link_.deadline_misses.load(std::memory_order_relaxed); }
  std::uint64_t status_dropped() const { return link_.status_dropped.load(std::memory_order_relaxed); }
  std::uint64_t commands_deferred() const { return link_.commands_deferred.load(std::memory_order_relaxed); }
  std::size_t axes() const { return axes_.size(); }

 private:
  // Non-RT. Checks each configuration request; a good one goes to the cycle, a bad one is logged and dropped.
  void validate_requests(ConfigInbox& configs);

  // Non-RT. Logs each change of an axis's link state, with the reason.
  void report_link(std::size_t i, Axis& a, ControllerState& shown);

  // Non-RT. What an envelope check found, in words with the parameter to change.
  static std::string describe_outside(std::uint32_t fault, double value, double limit);

  // Non-RT. Logs the machine states the cycle refused (counted as they come), at most once a second each.
  void report_refused_states();

  // Non-RT. Logs why the cycle stopped an axis.
  void report_trips();


  // RT-safe. One MachineState: every axis's cycle, one command for all of them, one status tick. source: the
  // id of the DDS writer of this sample. A state of another machine is ignored; one with another number of axes
  // than this controller serves is refused, and nothing answers it: the plant's watchdog and this controller's
  // take the safe action. Both are counted and logged by the helper.
  void tick(std::int64_t start_ns, std::uint64_t source);

  // Lockstep only, in the cycle: waits while the queues to the status helper are more than half full (a lockstep
  // loop outruns the helper and the monitor several times over), never past give_up_ns (a quarter of the plant's
  // lockstep timeout after the state came). In lockstep the plant's clock waits for the answer, so this costs wall
  // time only, and no status row is dropped. Not RT-safe: it sleeps; a realtime plant never makes it wait.
  void wait_for_status_room(std::int64_t give_up_ns);

  // RT-safe. Axis i of this tick's state: its session steps, its command entry and status row are filled.
  // Returns whether the plant applied this controller's commands on it.
  bool step_axis(std::uint32_t i, std::int64_t start_ns, std::uint64_t source, bool disable, bool enable);

  // Set up once, read by every thread.
  const NodeConfig config_;
  const control::AxisConfig base_config_;  // the configuration at setup: all but the tuning stays so
  std::vector<std::unique_ptr<Axis>> axes_;  // sized once at setup
  tribo::dds::RequestInbox& requests_;
  const bool standby_;
  const std::uint32_t machine_;     // run.machine: the only machine whose states this controller answers
  static constexpr std::int64_t kDeadlinePeriods = kWatchdogPeriods;
  const std::int64_t period_ns_;    // rt.period_s: the tick of a plant that does not say its own
  std::uint64_t own_id_ = 0;
  fdds::DataWriter* command_writer_ = nullptr;
  const tribo::dds::AnnouncedWriters* announced_ = nullptr;  // set before the first sample (trust())
  CycleLiveness liveness_;

  // The cycle's own (the Fast DDS receive thread that runs on_data_available()): nothing else touches it.
  struct CycleSide {
    msg::MachineState state;
    fdds::SampleInfo info;
    msg::MachineCommand command;       // one entry per axis
    bool lockstep = false;             // the newest state's plant runs in lockstep
    std::uint64_t states_skipped = 0;
    std::uint64_t tick_seq = 0;        // +1 per tick recorded: the monitor's loss check
    std::array<AxisRow, TRIBO_MAX_AXES> rows_out{};  // this tick's rows, filled axis by axis
  } cycle_;

  // The plant watchdog's own (watchdog_loop()).
  struct WatchdogSide {
    msg::MachineCommand safe_command;  // every axis zero force, disabled
    std::int64_t deadline_counted_ns = 0;  // the last deadline counted as missed
  } watchdog_;

  // The helper thread's own (status_loop()).
  struct HelperSide {
    std::vector<control::Tuning> published_tuning;  // each axis's tuning in effect, as the cycle handed it over
    std::function<std::string(std::uint64_t)> describe_writer;
    std::uint64_t other_shown = 0, refused_shown = 0;
    std::int64_t refusals_shown_ns = 0;
    ResourceSampler resources;
  } helper_;

  // Between the threads: lock-free queues (each with one producer and one consumer, named below) and atomics.
  struct Link {
    explicit Link(std::int64_t tick_ns) : loss_ns(tick_ns), deadline_ns(kDeadlinePeriods * tick_ns) {}
    // The cycle -> the helper: about 4 s of ticks at 1 axis, 0.5 s at 64 axes (the helper drains them every 15 ms).
    SpscQueue<TickRow, 4096> ticks;
    SpscQueue<AxisRow, 32768> rows;
    // The helper -> the cycle: validated configuration requests.
    SpscQueue<TuningChange, 64> tunings;
    // The cycle -> the helper: tunings in effect (at most the 64 the helper validated since its last pass, so 128
    // cannot overflow while the helper runs), and why an axis stopped (one per latch, until an enable).
    SpscQueue<TuningChange, 128> applied;
    SpscQueue<TripEvent, 64> trips;
    std::atomic<std::uint64_t> events_dropped{0};
    // The plant watchdog counts in the plant's ticks (MachineState.tick_timeout_ns: a period in realtime, the
    // lockstep timeout in lockstep), set by the cycle from each state.
    std::atomic<std::int64_t> loss_ns;      // a driven axis silent this long when a deadline passes is lost
    std::atomic<std::int64_t> deadline_ns;  // the plant watchdog's deadline: kDeadlinePeriods ticks without a state
    std::atomic<std::uint64_t> last_state_seq{0};
    std::atomic<std::int64_t> last_arrival_ns{0};  // when the newest state of this machine arrived
    std::atomic<std::uint64_t> commands_deferred{0};  // ticks whose command was not sent: the watchdog held the writer
    std::atomic<std::uint64_t> other_machine{0};   // states of another machine, ignored
    std::atomic<std::uint32_t> last_other_machine{0};
    std::atomic<std::uint64_t> states_refused{0};  // states with another axis count, refused
    std::atomic<std::uint32_t> last_refused_axes{0};
    std::atomic<std::uint64_t> cycles{0};
    std::atomic<std::uint64_t> deadline_misses{0};
    std::atomic<std::uint64_t> status_dropped{0};
  } link_;

  // The command writer belongs to whoever claims it (the cycle or the plant watchdog): a command is numbered and
  // written under the claim, so the commands reach the writer in their sequence. RT-safe, never waits; acquire and
  // release order command_seq_ and the sample with the claim.
  bool claim_writer() noexcept { return !writing_.exchange(true, std::memory_order_acquire); }
  void release_writer() noexcept { writing_.store(false, std::memory_order_release); }
  std::atomic<bool> writing_{false};
  std::uint64_t command_seq_ = 0;  // +1 per command; only under the writer's claim
};

}  // namespace tribo::controller_node
