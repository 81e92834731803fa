// tribo-controller: the control core on DDS. On every MachineState (every axis of one plant tick) it runs PD +
// observer + compensation for each axis and answers with one MachineCommand, in the Fast DDS receive thread
// (SCHED_FIFO, set before the participant is created so that thread inherits it). One process serves one machine
// (run.machine) of run.axes axes.
// Status goes through a lock-free queue to a helper thread that writes it reliably in batches, so the cycle
// never waits for the monitor. A PlantSupervisor per axis decides whether a sample may be driven: the plant
// watchdog thread reports a lost plant (and sends zero force at once), another plant or a jump latches, and
// `tribo enable controller` releases once the samples are consistent. `tribo configure` switches scheme and
// gains at a cycle boundary, bumpless. With controller.role = standby the commands go out at a lower ownership
// strength: the plant applies them only when the active controller stops.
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
#include "tribo/control/axis_session.hpp"
#include "tribo/control/config.hpp"
#include "tribo/control/envelope.hpp"
#include "tribo/dds/node.hpp"
#include "tribo/dds/participant.hpp"
#include "tribo/dds/requests.hpp"
#include "tribo/dds/service.hpp"
#include "tribo/dds/topics.hpp"

namespace {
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

// One tick's status and one axis's, plain data so they can cross the lock-free queues (the IDL classes are not
// trivially copyable). The cycle pushes a tick's axis rows, then the tick: the helper reads the tick and takes
// exactly its rows.
struct TickSample {
  std::uint64_t seq, state_seq, states_skipped, states_refused;
  std::int64_t state_sample_time_ns, cycle_start_ns, sample_age_ns, compute_ns, wake_latency_ns,
      plant_wake_latency_ns;
  double plant_cpu_time_ms, plant_rss_kib, plant_minor_faults;
  std::uint32_t axis_count;
};
struct AxisRow {
  std::uint32_t axis;
  double setpoint_m, position_m, velocity_mps, pd_force_n, friction_estimate_n, command_n, c_hat, applied_force_n,
      true_friction_n;
  bool saturated, input_valid, in_control, blending;
  std::int64_t plant_command_latency_ns;
  std::uint64_t plant_commands_missed, config_revision;
  std::uint32_t plant_fault_flags, faults, consistent_samples;
  msg::Scheme scheme;
  msg::ControllerState state;
};

msg::ControllerState to_msg(control::LinkState s, bool standby) noexcept {
  switch (s) {
    case control::LinkState::active: return standby ? msg::CONTROLLER_STANDBY : msg::CONTROLLER_ACTIVE;
    case control::LinkState::latched: return msg::CONTROLLER_LATCHED;
    case control::LinkState::waiting: break;
  }
  return msg::CONTROLLER_WAITING;
}

// Everything one axis keeps between cycles. The atomics are shared with the plant watchdog and the helper
// thread; the rest belongs to the cycle.
struct Axis {
  Axis(unsigned id, const control::AxisConfig& config, const ProfileSet& model,
       const control::SupervisorConfig& supervision, const control::EnvelopeLimits& limits,
       const control::Trajectory& reference, const control::SessionConfig& policy)
      : session(id, config, model, supervision, limits, reference, policy) {}
  control::AxisSession session;       // supervisor, envelope, core and the policy between them
  std::uint64_t config_revision = 0;
  std::atomic<bool> driving{false};
  std::atomic<bool> loss_pending{false};
  std::atomic<std::int64_t> loss_silence_ns{-1};   // for the log: how long the plant was silent when detected
  std::atomic<std::int64_t> origin_out_ns{0};      // origin_ns, for the published configuration
  std::atomic<std::int64_t> origin_in_ns{0};       // the active controller's origin, for a standby
  std::atomic<double> c_hat_in{std::numeric_limits<double>::quiet_NaN()};  // the active controller's c^, for a standby
  std::atomic<std::uint32_t> link{0};              // for the log: msg::ControllerState of the last cycle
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
  // RT-safe: copies into the queue; the helper thread validates and logs.
  void on_data_available(fdds::DataReader* reader) override {
    while (reader->take_next_sample(&request_, &info_) == ReturnCode_t::RETCODE_OK) {
      if (!info_.valid_data) continue;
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
  msg::ControllerConfig request_;
  fdds::SampleInfo info_;
};

class ControllerNode : public fdds::DataReaderListener {
 public:
  // Setup: one control core and supervisor per axis, each with its axis's model profile.
  ControllerNode(const Params& params, tribo::dds::RequestInbox& requests)
      : params_(params), base_config_(control::axis_config_from(params)), requests_(requests),
        standby_(params.controller.role == "standby"),
        machine_(static_cast<std::uint32_t>(params.run.machine)),
        loss_ns_(static_cast<std::int64_t>(params.rt.period_s * 1e9)), deadline_ns_(kDeadlinePeriods * loss_ns_) {
    const control::AxisConfig& config = base_config_;
    const control::SupervisorConfig supervision = control::supervisor_config_from(params);
    const control::EnvelopeLimits limits = control::envelope_from(params);
    const control::Trajectory reference = control::reference_from(params);
    const control::SessionConfig policy{standby_, params.controller.observer_on_enable == "reset",
                                        params.controller.start == "auto"};
    for (int a = 0; a < params.run.axes; ++a) {
      const auto id = static_cast<unsigned>(a);
      axes_.push_back(std::make_unique<Axis>(id, config, controller_profile(params, id), supervision, limits,
                                             reference, policy));
      published_tuning_.push_back(axes_.back()->session.core().tuning());
    }
    for (msg::MachineCommand* c : {&command_, &safe_command_}) {
      c->machine(machine_);
      c->axes().resize(axes_.size());  // zero force, disabled
    }
    state_.axes().reserve(TRIBO_MAX_AXES);  // deserializing a state never allocates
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
    command_writer_->register_instance(&command_);
    command_writer_->write(&command_);
  }

  // RT: runs in the Fast DDS receive thread for every MachineState.
  // RT-safe: no allocation (fixed-size types, preallocated history), no locks of ours, no logging; the only
  // syscalls are clock reads and the DDS write.
  void on_data_available(fdds::DataReader* reader) override {
    const CycleAllocationScope count_allocations;
    liveness_.enter(tribo::now_ns());
    TuningChange change;
    while (tunings_.pop(change)) {
      Axis& a = *axes_[change.axis];
      a.session.core().retune(change.tuning);
      change.revision = ++a.config_revision;
      // The helper publishes what the cycle applied, tuning and revision together, from this copy: it never reads
      // the core the cycle changes.
      if (!applied_.push(change)) events_dropped_.fetch_add(1, std::memory_order_relaxed);
    }
    while (reader->take_next_sample(&state_, &info_) == ReturnCode_t::RETCODE_OK) {
      if (info_.valid_data) tick(tribo::now_ns(), tribo::dds::writer_id(info_.publication_handle));
    }
    liveness_.leave();
  }

  // RT: the plant watchdog thread (SCHED_FIFO, promoted with the cycle's threads). RT-safe: no allocation, no
  // lock; syscalls: clock reads, clock_nanosleep, the DDS write of a safe command. It sleeps until the newest
  // MachineState is deadline_ns_ (3 periods) old, so with samples arriving it wakes about every 2 periods. It
  // replaces the MachineState deadline QoS, whose timer Fast DDS restarts at every sample by waking its
  // event thread on the cycle's CPU (docs/timing.md: a quarter of the loop's median latency).
  void watchdog_loop() {
    pthread_setname_np(pthread_self(), "tribo-watchdog");
    while (!stop_requested()) {
      liveness_.beat();
      std::int64_t due = tribo::now_ns() + deadline_ns_;
      const std::int64_t last = last_arrival_ns_.load(std::memory_order_relaxed);
      if (last != 0) due = std::min(due, std::max(last, deadline_counted_ns_) + deadline_ns_);
      sleep_until_ns(due);
      const std::int64_t now = tribo::now_ns();
      const std::int64_t newest = last_arrival_ns_.load(std::memory_order_relaxed);
      if (newest == 0 || now - std::max(newest, deadline_counted_ns_) < deadline_ns_) continue;
      deadline_counted_ns_ = now;
      deadline_misses_.fetch_add(1, std::memory_order_relaxed);
      on_silence(now);
    }
  }

  // RT-safe (the plant watchdog). A deadline passed without a MachineState: every axis that was driven is lost
  // when the machine has been silent for more than a period; the output of every axis goes to zero now (one safe
  // command), and the cycle latches the lost axes when (if) samples come again.
  void on_silence(std::int64_t now) {
    const std::int64_t silent_ns = now - last_arrival_ns_.load(std::memory_order_relaxed);
    if (silent_ns <= loss_ns_) return;
    bool lost = false;
    for (auto& a : axes_) {
      if (!a->driving.load(std::memory_order_relaxed)) continue;
      a->driving.store(false, std::memory_order_relaxed);
      a->loss_pending.store(true, std::memory_order_relaxed);
      a->loss_silence_ns.store(silent_ns, std::memory_order_relaxed);
      lost = true;
    }
    if (!lost) return;
    safe_command_.seq(command_seq_.fetch_add(1, std::memory_order_relaxed) + 1);
    safe_command_.answers_seq(last_state_seq_.load(std::memory_order_relaxed));
    command_writer_->write(&safe_command_);  // every axis: zero force, disabled
  }

  // Non-RT helper thread: drains the status queues into batches of whole ticks for the reliable status writer,
  // validates configuration requests, republishes the configuration when it changed, and logs what the cycle
  // decided.
  void status_loop(fdds::DataWriter* writer, fdds::DataWriter* config_writer, ConfigInbox& configs) {
    make_thread_normal();
    msg::ControllerStatusBatch batch;
    batch.machine(machine_);
    batch.ticks().reserve(TRIBO_STATUS_BATCH);
    batch.axes().reserve(TRIBO_STATUS_BATCH_AXES);
    std::vector<std::uint64_t> published_revision(axes_.size(), 0);
    std::vector<std::uint64_t> applied_revision(axes_.size(), 0);  // the newest the cycle applied
    std::vector<std::int64_t> published_origin(axes_.size(), 0);
    std::vector<std::uint32_t> shown_link(axes_.size(), msg::CONTROLLER_WAITING);
    auto send = [&] {
      if (batch.ticks().empty()) return;
      writer->write(&batch);
      batch.ticks().clear();
      batch.axes().clear();
    };
    TickSample t{};
    AxisRow r{};
    bool more = true;
    while (more) {
      const bool stopping = stop_requested();
      std::size_t drained = 0;
      while (ticks_.pop(t)) {
        if (batch.ticks().size() == TRIBO_STATUS_BATCH || batch.axes().size() + t.axis_count > TRIBO_STATUS_BATCH_AXES) {
          send();
        }
        batch.ticks().emplace_back();
        fill(batch.ticks().back(), t);
        for (std::uint32_t i = 0; i < t.axis_count && rows_.pop(r); ++i) {
          batch.axes().emplace_back();
          fill(batch.axes().back(), r);
        }
        ++drained;
      }
      send();
      report_trips();
      report_refused_states();
      TuningChange applied;
      while (applied_.pop(applied)) {
        published_tuning_[applied.axis] = applied.tuning;
        applied_revision[applied.axis] = applied.revision;
      }
      if (const std::uint64_t lost = events_dropped_.exchange(0, std::memory_order_relaxed)) {
        spdlog::error("{} events of the cycle (tunings applied, axes stopped) did not fit the queue to this thread",
                      lost);
      }
      for (std::size_t i = 0; i < axes_.size(); ++i) {
        Axis& a = *axes_[i];
        report_link(i, a, shown_link[i]);
        const std::uint64_t rev = applied_revision[i];
        const std::int64_t origin = a.origin_out_ns.load(std::memory_order_relaxed);
        if ((rev != published_revision[i] || origin != published_origin[i]) && config_writer) {
          publish_config(config_writer, static_cast<unsigned>(i), rev);
          if (rev != published_revision[i]) {
            spdlog::info("axis {}: configuration revision {} in effect: scheme {}", i, rev,
                         control::scheme_name(published_tuning_[i].scheme));
          }
          published_revision[i] = rev;
          published_origin[i] = origin;
        }
      }
      validate_requests(configs);
      more = !stopping || drained > 0;
      if (more) std::this_thread::sleep_for(std::chrono::milliseconds(kStatusPeriodMs));
    }
  }

  // Setup, or the helper thread: the configuration of an axis as published (latched, so a late monitor learns it).
  // The tuning is the copy the cycle handed over (published_tuning_); the rest of the configuration never changes
  // after setup.
  void publish_config(fdds::DataWriter* writer, unsigned axis, std::uint64_t revision) {
    const control::Tuning t = published_tuning_[axis];
    const control::AxisConfig& c = base_config_;
    msg::ControllerConfig m;
    m.axis(axis);
    m.revision(revision);
    m.scheme(tribo::dds::to_msg(t.scheme));
    m.kp_n_per_m(t.gains.kp_n_per_m);
    m.kd_n_s_per_m(t.gains.kd_n_s_per_m);
    m.observer_k(t.k);
    m.observer_mu(t.mu);
    m.mass_kg(c.estimator.observer.mass_kg);
    m.c_hat_initial(c.estimator.observer.c_hat_initial);
    m.force_limit_n(c.output.force_limit_n);
    m.reference_low_m(params_.reference.low_m);
    m.reference_high_m(params_.reference.high_m);
    m.reference_period_s(params_.reference.period_s);
    m.bumpless_step_n(c.output.bumpless_step_n);
    m.reference_origin_ns(axes_[axis]->origin_out_ns.load(std::memory_order_relaxed));
    writer->write(&m);
  }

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
  void set_writer_names(std::function<std::string(std::uint64_t)> describe) { describe_writer_ = std::move(describe); }

  std::uint64_t cycles() const { return cycles_.load(std::memory_order_relaxed); }
  // The plant watchdog beats it, the cycle marks when it is inside: what systemd's watchdog is fed on.
  CycleLiveness& liveness() { return liveness_; }
  std::uint64_t deadline_misses() const { return deadline_misses_.load(std::memory_order_relaxed); }
  std::uint64_t status_dropped() const { return status_dropped_.load(std::memory_order_relaxed); }
  std::size_t axes() const { return axes_.size(); }

 private:
  // Non-RT. Checks each configuration request; a good one goes to the cycle, a bad one is logged and dropped.
  void validate_requests(ConfigInbox& configs) {
    if (const std::uint64_t lost = configs.dropped.exchange(0, std::memory_order_relaxed)) {
      spdlog::error("{} configuration requests dropped: more than 64 arrived between two checks", lost);
    }
    TuningChange c;
    while (configs.raw.pop(c)) {
      if (c.axis >= axes_.size()) {
        spdlog::error("configuration request for axis {} refused: this controller serves axes 0..{}", c.axis,
                      axes_.size() - 1);
        continue;
      }
      const char* problem = control::AxisController::check(c.tuning, axes_[c.axis]->session.have_profile());
      if (*problem != '\0') {
        spdlog::error("configuration request for axis {} refused: {}", c.axis, problem);
        continue;
      }
      if (!tunings_.push(c)) spdlog::error("configuration request for axis {} dropped: queue full", c.axis);
    }
  }

  // Non-RT. Logs each change of an axis's link state, with the reason.
  void report_link(std::size_t i, Axis& a, std::uint32_t& shown) {
    const std::int64_t silent = a.loss_silence_ns.exchange(-1, std::memory_order_relaxed);
    if (silent >= 0) {
      spdlog::warn("axis {}: plant lost: no state for {:.2f} ms (watchdog); output zero", i, silent * 1e-6);
    }
    const std::int32_t enabled = a.enable_result.exchange(-1, std::memory_order_relaxed);
    if (enabled == static_cast<std::int32_t>(control::EnableResult::not_ready)) {
      spdlog::warn("axis {}: enable refused: the plant's samples are not consistent yet (need {} in a row)", i,
                   params_.controller.consistent_samples);
    } else if (enabled == static_cast<std::int32_t>(control::EnableResult::outside_envelope)) {
      spdlog::warn("axis {}: enable refused: the axis is outside its envelope ({}); move it back inside first", i,
                   describe_outside(a.refused_fault.load(std::memory_order_relaxed),
                                    a.refused_value.load(std::memory_order_relaxed),
                                    a.refused_limit.load(std::memory_order_relaxed)));
    } else if (enabled == static_cast<std::int32_t>(control::EnableResult::enabled)) {
      spdlog::info("axis {}: enabled by the operator", i);
    }
    const std::uint32_t link = a.link.load(std::memory_order_relaxed);
    if (link == shown) return;
    const std::uint32_t f = a.faults.load(std::memory_order_relaxed);
    switch (link) {
      case msg::CONTROLLER_ACTIVE:
        if (standby_ && shown == msg::CONTROLLER_STANDBY) {
          spdlog::warn("axis {}: failover: the plant applies this standby's commands now (the active controller "
                       "stopped writing); an expected takeover, driving the plant", i);
        } else {
          spdlog::info("axis {}: driving the plant", i);
        }
        break;
      case msg::CONTROLLER_STANDBY: spdlog::info("axis {}: hot standby, observer warm", i); break;
      case msg::CONTROLLER_LATCHED:
        spdlog::warn("axis {}: LATCHED, zero force ({}); `tribo enable controller` takes the plant that is writing "
                     "now", i, control::fault_names(f));
        break;
      default: spdlog::info("axis {}: waiting for consistent plant samples", i); break;
    }
    shown = link;
  }

  // Non-RT. What an envelope check found, in words with the parameter to change.
  static std::string describe_outside(std::uint32_t fault, double value, double limit) {
    switch (fault) {
      case control::kFaultFollowingError:
        return fmt::format("following error |x - x_d| = {:.6g} m beyond the limit {:.6g} m "
                           "(controller.following_error_m + |v| controller.following_error_per_speed_s)", value, limit);
      case control::kFaultTravel:
        return fmt::format("position x = {:.6g} m beyond the soft travel limit {:.6g} m (controller.travel_{}_m)",
                           value, limit, value < limit ? "min" : "max");
      case control::kFaultSpeed:
        return fmt::format("speed |v| = {:.6g} m/s beyond controller.max_speed_mps = {:.6g} m/s", value, limit);
      default: return "inside";
    }
  }

  // Non-RT. Logs the machine states the cycle refused (counted as they come), at most once a second each.
  void report_refused_states() {
    const std::int64_t now = tribo::now_ns();
    if (now - refusals_shown_ns_ < 1'000'000'000) return;
    const std::uint64_t other = other_machine_.load(std::memory_order_relaxed);
    if (other != other_shown_ || states_refused_.load(std::memory_order_relaxed) != refused_shown_) {
      refusals_shown_ns_ = now;
    }
    if (other != other_shown_) {
      spdlog::error("{} states of machine {} ignored ({} so far): this controller serves machine {} (run.machine)",
                    other - other_shown_, last_other_machine_.load(std::memory_order_relaxed), other, machine_);
      other_shown_ = other;
    }
    const std::uint64_t refused = states_refused_.load(std::memory_order_relaxed);
    if (refused != refused_shown_) {
      spdlog::error("{} states of machine {} with {} axes refused ({} so far): this controller serves {} axes "
                    "(run.axes); no command answers them, so the plant's watchdog zeroes its force and this "
                    "controller's latches every driven axis", refused - refused_shown_, machine_,
                    last_refused_axes_.load(std::memory_order_relaxed), refused, axes_.size());
      refused_shown_ = refused;
    }
  }

  // Non-RT. Logs why the cycle stopped an axis.
  void report_trips() {
    TripEvent t{};
    while (trips_.pop(t)) {
      if (t.fault & control::kEnvelopeFaults) {
        spdlog::error("axis {}: STOPPED at state {}: {}; x = {:.6g} m, v = {:.6g} m/s, x_d = {:.6g} m; zero force, "
                      "latched until `tribo enable controller` (refused while the axis is outside)",
                      t.axis, t.state_seq, describe_outside(t.fault & control::kEnvelopeFaults, t.value, t.limit),
                      t.position_m, t.velocity_mps, t.setpoint_m);
      }
      if (t.fault & control::kFaultObserver) {
        spdlog::error("axis {}: STOPPED at state {}: the observer's state was not finite; reset to c^0, zero force, "
                      "latched until `tribo enable controller`", t.axis, t.state_seq);
      }
      if (t.fault & control::kFaultForeignWriter) {
        spdlog::error("axis {}: STOPPED at state {}: for {} samples the plant applied the commands of {}, not this "
                      "controller's, while it drove the plant; zero force and not fighting for the plant, latched "
                      "until `tribo enable controller`", t.axis, t.state_seq, kForeignSamples,
                      describe_writer_ ? describe_writer_(t.writer) : fmt::format("writer {:016x}", t.writer));
      }
    }
  }

  void fill(msg::ControllerTick& out, const TickSample& t) const {
    out.seq(t.seq);
    out.state_seq(t.state_seq);
    out.state_sample_time_ns(t.state_sample_time_ns);
    out.cycle_start_ns(t.cycle_start_ns);
    out.sample_age_ns(t.sample_age_ns);
    out.compute_ns(t.compute_ns);
    out.wake_latency_ns(t.wake_latency_ns);
    out.plant_wake_latency_ns(t.plant_wake_latency_ns);
    out.states_skipped(t.states_skipped);
    out.states_refused(t.states_refused);
    out.status_dropped(status_dropped_.load(std::memory_order_relaxed));
    out.cycle_allocations(tribo::cycle_allocations());
    out.deadline_misses(deadline_misses_.load(std::memory_order_relaxed));
    out.cpu_time_ms(resources_.cpu_time_ms());
    out.rss_kib(resources_.rss_kib());
    out.minor_faults(resources_.minor_faults());
    out.plant_cpu_time_ms(t.plant_cpu_time_ms);
    out.plant_rss_kib(t.plant_rss_kib);
    out.plant_minor_faults(t.plant_minor_faults);
    out.controller_id(own_id_);
    out.axis_count(t.axis_count);
  }
  static void fill(msg::AxisStatus& out, const AxisRow& r) {
    out.axis(r.axis);
    out.scheme(r.scheme);
    out.setpoint_m(r.setpoint_m);
    out.position_m(r.position_m);
    out.velocity_mps(r.velocity_mps);
    out.error_m(r.position_m - r.setpoint_m);
    out.pd_force_n(r.pd_force_n);
    out.friction_estimate_n(r.friction_estimate_n);
    out.command_n(r.command_n);
    out.c_hat(r.c_hat);
    out.applied_force_n(r.applied_force_n);
    out.true_friction_n(r.true_friction_n);
    out.saturated(r.saturated);
    out.input_valid(r.input_valid);
    out.plant_command_latency_ns(r.plant_command_latency_ns);
    out.plant_commands_missed(r.plant_commands_missed);
    out.plant_fault_flags(r.plant_fault_flags);
    out.state(r.state);
    out.faults(r.faults);
    out.consistent_samples(r.consistent_samples);
    out.in_control(r.in_control);
    out.config_revision(r.config_revision);
    out.blending(r.blending);
  }

  // RT-safe. One MachineState: every axis's cycle, one command for all of them, one status tick. source: the
  // id of the DDS writer of this sample. A state of another machine is ignored; one with another number of axes
  // than this controller serves is refused, and nothing answers it: the plant's watchdog and this controller's
  // take the safe action. Both are counted and logged by the helper.
  void tick(std::int64_t start_ns, std::uint64_t source) {
    if (state_.machine() != machine_) {
      last_other_machine_.store(state_.machine(), std::memory_order_relaxed);
      other_machine_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    if (state_.axes().size() != axes_.size()) {
      last_refused_axes_.store(static_cast<std::uint32_t>(state_.axes().size()), std::memory_order_relaxed);
      states_refused_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    last_arrival_ns_.store(start_ns, std::memory_order_relaxed);
    const std::uint64_t last_seq = last_state_seq_.load(std::memory_order_relaxed);
    if (last_seq != 0 && state_.seq() > last_seq + 1) states_skipped_ += state_.seq() - last_seq - 1;
    last_state_seq_.store(state_.seq(), std::memory_order_relaxed);
    const std::uint64_t disable = requests_.disable.exchange(0, std::memory_order_relaxed);
    const std::uint64_t enable = requests_.enable.exchange(0, std::memory_order_relaxed);

    bool record = !standby_;  // a standby's ticks are its own business until the plant applies its commands
    for (std::uint32_t i = 0; i < axes_.size(); ++i) {
      const std::uint64_t bit = 1ULL << i;  // i < TRIBO_MAX_AXES = 64
      record |= step_axis(i, start_ns, source, (disable & bit) != 0, (enable & bit) != 0);
    }
    command_.seq(command_seq_.fetch_add(1, std::memory_order_relaxed) + 1);
    command_.answers_seq(state_.seq());
    command_.state_sample_time_ns(state_.sample_time_ns());
    command_writer_->write(&command_);
    const std::int64_t end_ns = tribo::now_ns();
    cycles_.fetch_add(1, std::memory_order_relaxed);
    if (!record) return;

    // The tick's rows, then the tick (the helper reads the tick, then takes its rows): whole ticks or none. A
    // dropped tick still takes its seq, so the record shows the gap.
    const std::uint64_t seq = ++tick_seq_;
    if (ticks_.free_slots() == 0 || rows_.free_slots() < axes_.size()) {
      status_dropped_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    for (std::uint32_t i = 0; i < axes_.size(); ++i) rows_.push(rows_out_[i]);
    TickSample t{};
    t.seq = seq;
    t.state_seq = state_.seq();
    t.states_skipped = states_skipped_;
    t.states_refused = states_refused_.load(std::memory_order_relaxed);
    t.state_sample_time_ns = state_.sample_time_ns();
    t.cycle_start_ns = start_ns;
    t.sample_age_ns = start_ns - state_.sample_time_ns();
    t.compute_ns = end_ns - start_ns;
    t.wake_latency_ns = start_ns - state_.publish_time_ns();
    t.plant_wake_latency_ns = state_.wake_latency_ns();
    t.plant_cpu_time_ms = state_.cpu_time_ms();
    t.plant_rss_kib = state_.rss_kib();
    t.plant_minor_faults = state_.minor_faults();
    t.axis_count = static_cast<std::uint32_t>(axes_.size());
    ticks_.push(t);
  }

  // RT-safe. Axis i of this tick's state: its session steps, its command entry and status row are filled.
  // Returns whether the plant applied this controller's commands on it.
  bool step_axis(std::uint32_t i, std::int64_t start_ns, std::uint64_t source, bool disable, bool enable) {
    Axis& axis = *axes_[i];
    const msg::AxisState& in_state = state_.axes()[i];
    if (axis.loss_pending.load(std::memory_order_relaxed) && axis.loss_pending.exchange(false)) {
      axis.session.on_loss();
    }
    if (disable) axis.session.disable();
    if (enable) {
      const control::EnableResult r = axis.session.enable();
      if (r == control::EnableResult::outside_envelope) {
        const control::EnvelopeCheck& outside = axis.session.last_check();
        axis.refused_fault.store(outside.fault, std::memory_order_relaxed);
        axis.refused_value.store(outside.value, std::memory_order_relaxed);
        axis.refused_limit.store(outside.limit, std::memory_order_relaxed);
      }
      axis.enable_result.store(static_cast<std::int32_t>(r), std::memory_order_relaxed);
    }

    control::SessionSample sample;
    sample.source = source;
    sample.seq = state_.seq();
    sample.sample_time_ns = state_.sample_time_ns();
    sample.arrival_ns = start_ns;
    sample.position_m = in_state.position_m();
    sample.velocity_mps = in_state.velocity_mps();
    sample.applied_force_n = in_state.applied_force_n();
    sample.command_source = in_state.command_source();
    sample.followed_origin_ns = axis.origin_in_ns.load(std::memory_order_relaxed);
    sample.followed_c_hat = axis.c_hat_in.load(std::memory_order_relaxed);
    const control::SessionStep r = axis.session.step(sample);
    const control::CycleInput& in = r.in;
    const control::CycleOutput& out = r.out;
    if (r.origin_changed) axis.origin_out_ns.store(axis.session.origin_ns(), std::memory_order_relaxed);
    if (r.trip != 0) {
      const TripEvent t{i, r.trip, r.envelope.value, r.envelope.limit, in.position_m, in.velocity_mps,
                        in.setpoint_m, sample.command_source, state_.seq()};
      if (!trips_.push(t)) events_dropped_.fetch_add(1, std::memory_order_relaxed);
    }
    axis.driving.store(r.drive, std::memory_order_relaxed);
    msg::AxisCommand& command = command_.axes()[i];
    command.force_n(out.command_n);
    command.enable(r.enable);

    const msg::ControllerState link = to_msg(axis.session.supervisor().state(), standby_ && !r.in_control);
    axis.link.store(link, std::memory_order_relaxed);
    axis.faults.store(axis.session.supervisor().faults(), std::memory_order_relaxed);

    AxisRow& row = rows_out_[i];
    row.axis = i;
    row.setpoint_m = in.setpoint_m;
    row.position_m = in.position_m;
    row.velocity_mps = in.velocity_mps;
    row.pd_force_n = out.pd_force_n;
    row.friction_estimate_n = out.friction_estimate_n;
    row.command_n = out.command_n;
    row.c_hat = out.c_hat;
    row.applied_force_n = in.applied_force_n;
    row.true_friction_n = in_state.true_friction_n();
    row.saturated = out.saturated;
    row.input_valid = out.input_valid;
    row.in_control = r.in_control;
    row.blending = out.blending;
    row.plant_command_latency_ns = in_state.command_latency_ns();
    row.plant_commands_missed = in_state.commands_missed();
    row.config_revision = axis.config_revision;
    row.plant_fault_flags = in_state.fault_flags();
    row.faults = axis.session.supervisor().faults();
    row.consistent_samples = axis.session.supervisor().consistent_run();
    row.scheme = tribo::dds::to_msg(axis.session.core().config().scheme);
    row.state = link;
    return r.in_control;
  }

  const Params params_;
  const control::AxisConfig base_config_;  // the configuration at setup: all but the tuning stays so
  std::vector<std::unique_ptr<Axis>> axes_;  // sized once at setup
  tribo::dds::RequestInbox& requests_;
  const bool standby_;
  const std::uint32_t machine_;     // run.machine: the only machine whose states this controller answers
  static constexpr std::int64_t kDeadlinePeriods = kWatchdogPeriods;
  const std::int64_t loss_ns_;      // a driven axis silent this long when a deadline passes is lost
  const std::int64_t deadline_ns_;  // the plant watchdog's deadline: kDeadlinePeriods periods without a MachineState
  std::uint64_t own_id_ = 0;
  fdds::DataWriter* command_writer_ = nullptr;
  msg::MachineState state_;
  fdds::SampleInfo info_;
  msg::MachineCommand command_;       // written by the cycle, one entry per axis
  msg::MachineCommand safe_command_;  // written by the plant watchdog: every axis zero force, disabled
  std::atomic<std::uint64_t> command_seq_{0};  // +1 per command, from the cycle or the plant watchdog
  std::atomic<std::uint64_t> last_state_seq_{0};
  std::atomic<std::int64_t> last_arrival_ns_{0};  // when the newest state of this machine arrived
  std::int64_t deadline_counted_ns_ = 0;          // plant watchdog only: the last deadline counted as missed
  std::uint64_t states_skipped_ = 0;
  std::uint64_t tick_seq_ = 0;                    // +1 per tick recorded: the monitor's loss check
  std::atomic<std::uint64_t> other_machine_{0};   // states of another machine, ignored
  std::atomic<std::uint32_t> last_other_machine_{0};
  std::atomic<std::uint64_t> states_refused_{0};  // states with another axis count, refused
  std::atomic<std::uint32_t> last_refused_axes_{0};
  std::uint64_t other_shown_ = 0, refused_shown_ = 0;  // the helper's
  std::int64_t refusals_shown_ns_ = 0;
  std::array<AxisRow, TRIBO_MAX_AXES> rows_out_{};     // this tick's rows, filled axis by axis
  // About 4 s of ticks at 1 axis, 0.5 s at 64 axes: the helper drains them every 15 ms.
  SpscQueue<TickSample, 4096> ticks_;
  SpscQueue<AxisRow, 32768> rows_;
  SpscQueue<TuningChange, 64> tunings_;
  // The cycle -> the helper: tunings in effect (at most the 64 the helper validated since its last pass, so 128
  // cannot overflow while the helper runs), and why an axis stopped (one per latch, until an enable).
  SpscQueue<TuningChange, 128> applied_;
  SpscQueue<TripEvent, 64> trips_;
  std::atomic<std::uint64_t> events_dropped_{0};
  std::vector<control::Tuning> published_tuning_;  // the helper's copy of each axis's tuning in effect
  std::function<std::string(std::uint64_t)> describe_writer_;
  ResourceSampler resources_;
  std::atomic<std::uint64_t> cycles_{0};
  CycleLiveness liveness_;
  std::atomic<std::uint64_t> deadline_misses_{0};
  std::atomic<std::uint64_t> status_dropped_{0};
};

// A standby's view of the active controller's status: its c^.
class ActiveStatusReader : public fdds::DataReaderListener {
 public:
  explicit ActiveStatusReader(ControllerNode& node) : node_(node) {}
  void on_data_available(fdds::DataReader* reader) override {
    while (reader->take_next_sample(&batch_, &info_) == ReturnCode_t::RETCODE_OK) {
      if (info_.valid_data) node_.follow_status(batch_);
    }
  }

 private:
  ControllerNode& node_;
  msg::ControllerStatusBatch batch_;
  fdds::SampleInfo info_;
};

// A standby's view of the active controller's configuration (latched): its reference origin.
class ActiveConfigReader : public fdds::DataReaderListener {
 public:
  explicit ActiveConfigReader(ControllerNode& node) : node_(node) {}
  void on_data_available(fdds::DataReader* reader) override {
    while (reader->take_next_sample(&config_, &info_) == ReturnCode_t::RETCODE_OK) {
      if (info_.valid_data) node_.follow_origin(config_.axis(), config_.reference_origin_ns());
    }
  }

 private:
  ControllerNode& node_;
  msg::ControllerConfig config_;
  fdds::SampleInfo info_;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tribo-controller: PD + friction observer + compensation at the plant's rate, over DDS"};
  tribo::dds::CommonOptions common;
  tribo::dds::add_common_options(app, common);
  double duration_s = 0.0;
  app.add_option("--duration", duration_s, "stop after this many seconds (0: until SIGINT/SIGTERM)");
  CLI11_PARSE(app, argc, argv);
  tribo::dds::setup_logging("controller");

  try {
    const Params params = tribo::dds::load_params(common);
    // SCHED_FIFO after the DDS set-up (common/rt.hpp): memory lock and CPU now.
    const RtRequest rt{params.rt.controller_priority, params.rt.controller_cpu, true, true,
                       params.rt.memory_lock == "all"};
    RtOutcome outcome = apply_realtime(rt);
    install_stop_handlers();

    tribo::dds::RequestInbox requests(static_cast<unsigned>(params.run.axes), msg::TARGET_CONTROLLER);
    ConfigInbox configs;
    ControllerNode node(params, requests);
    tribo::dds::Participant participant(params.run.domain_id,
                                        common.qos_file.empty() ? tribo::dds::default_qos_file() : common.qos_file,
                                        "tribo-controller",
                                        tribo::dds::security_for(common, params.controller.role == "standby" ? "standby" : "controller"));
    node.set_writer_names([&participant](std::uint64_t id) { return participant.describe_writer(id); });
    const bool active = params.controller.role == "active";
    // The standby publishes neither configuration nor model profile: the active controller owns those topics.
    auto* config_writer =
        active ? participant.writer(tribo::dds::kControllerConfigTopic, tribo::dds::kLatchedWriterProfile) : nullptr;
    auto* status_writer = participant.writer(tribo::dds::kControllerStatusTopic, tribo::dds::kRecordWriterProfile);
    fdds::DataWriter* command_writer =
        participant.writer(tribo::dds::kMachineCommandTopic, tribo::dds::kCommandWriterProfile);
    node.attach(command_writer);
    if (active) {
      auto* profile_writer = participant.writer(tribo::dds::kFrictionProfileTopic, tribo::dds::kLatchedWriterProfile);
      for (int a = 0; a < params.run.axes; ++a) {
        node.publish_config(config_writer, static_cast<unsigned>(a), 0);
        msg::FrictionProfile prof = tribo::dds::to_msg(controller_profile(params, static_cast<unsigned>(a)),
                                                       static_cast<unsigned>(a), msg::PROFILE_MODEL, std::nan(""));
        profile_writer->write(&prof);
      }
    }
    ActiveConfigReader active_config(node);
    ActiveStatusReader active_status(node);
    if (!active) {
      participant.reader(tribo::dds::kControllerConfigTopic, tribo::dds::kLatchedReaderProfile, &active_config);
      participant.reader(tribo::dds::kControllerStatusTopic, tribo::dds::kRecordReaderProfile, &active_status);
    }
    participant.reader(tribo::dds::kOperatorRequestTopic, tribo::dds::kRequestReaderProfile, &requests);
    participant.reader(tribo::dds::kConfigRequestTopic, tribo::dds::kRequestReaderProfile, &configs);

    std::thread status_thread([&] { node.status_loop(status_writer, config_writer, configs); });
    std::thread waitset_thread;
    fdds::DataReader* state_reader = nullptr;
    if (params.rt.controller_wait == "listener") {
      state_reader = participant.reader(tribo::dds::kMachineStateTopic, tribo::dds::kCyclicReaderProfile, &node,
                                        fdds::StatusMask::data_available());
    } else {
      // No listener: a thread of ours (SCHED_FIFO, inherited) runs the cycle when the WaitSet reports data.
      fdds::DataReader* reader = participant.reader(tribo::dds::kMachineStateTopic, tribo::dds::kCyclicReaderProfile,
                                                    nullptr, fdds::StatusMask::none());
      state_reader = reader;
      reader->get_statuscondition().set_enabled_statuses(fdds::StatusMask::data_available());
      waitset_thread = std::thread([&node, reader] {
        pthread_setname_np(pthread_self(), "tribo-cycle");
        fdds::WaitSet waitset;
        waitset.attach_condition(reader->get_statuscondition());
        fdds::ConditionSeq triggered;
        triggered.reserve(4);
        const eprosima::fastrtps::Duration_t timeout(0, 100000000);
        while (!stop_requested()) {
          if (waitset.wait(triggered, timeout) == ReturnCode_t::RETCODE_OK) node.on_data_available(reader);
        }
      });
    }
    std::thread watchdog_thread([&node] { node.watchdog_loop(); });
    promote_threads(rt, outcome);  // Fast DDS's threads, the watchdog, the WaitSet thread; not the status thread
    tribo::dds::log_realtime_outcome(outcome, rt);
    spdlog::info("{} axes, {} controller, scheme {}, Kp {} N/m, Kd {} N s/m, k {}, mu {}, force limit {} N; start {}, "
                 "on plant loss {}; waiting for plant states", params.run.axes, params.controller.role,
                 params.controller.scheme, params.controller.kp_n_per_m, params.controller.kd_n_s_per_m,
                 params.controller.k, params.controller.mu, params.controller.force_limit_n, params.controller.start,
                 params.controller.plant_loss);

    // Under systemd: ready once a plant's state and our commands matched (so a unit ordered after this one finds
    // a loop); a restarted controller is then waiting for an enable or standing by, never driving on its own
    // (packaging/systemd/tribo-controller.service sets controller.start=enable).
    tribo::dds::ServiceNotifier service(
        node.liveness(),
        [state_reader, command_writer] {
          fdds::SubscriptionMatchedStatus in;
          fdds::PublicationMatchedStatus out;
          return state_reader->get_subscription_matched_status(in) == ReturnCode_t::RETCODE_OK &&
                 command_writer->get_publication_matched_status(out) == ReturnCode_t::RETCODE_OK &&
                 in.current_count > 0 && out.current_count > 0;
        },
        "waiting for a plant: no MachineState writer and MachineCommand reader matched yet",
        params.controller.role == "standby" ? "matched a plant; standing by" : "matched a plant; its log says whether it drives");
    const std::int64_t end_ns = tribo::now_ns() + static_cast<std::int64_t>(duration_s * 1e9);
    while (!stop_requested() && (duration_s <= 0.0 || tribo::now_ns() < end_ns)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    request_stop();
    status_thread.join();
    watchdog_thread.join();
    if (waitset_thread.joinable()) waitset_thread.join();
    demote_threads();  // the teardown runs below the loops still running on this CPU
    spdlog::info("stopped after {} cycles; {} deadline misses on MachineState; {} status ticks dropped; {} heap "
                 "allocations inside cycles", node.cycles(), node.deadline_misses(), node.status_dropped(),
                 tribo::cycle_allocations());
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 0;
}
