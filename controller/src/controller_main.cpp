// tribo-controller: the control core on DDS. On every PlantState it runs PD + observer + compensation for that
// sample's axis and answers with an ActuatorCommand, in the Fast DDS receive thread (SCHED_FIFO, set before the
// participant is created so that thread inherits it). One process serves run.axes axes (keyed by axis id).
// Status goes through a lock-free queue to a helper thread that writes it reliably in batches, so the cycle
// never waits for the monitor.
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/core/condition/WaitSet.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include <atomic>
#include <cmath>
#include <thread>
#include <vector>

#include "tribo/common/alloc_counter.hpp"
#include "tribo/common/resources.hpp"
#include "tribo/common/signals.hpp"
#include "tribo/common/spsc_queue.hpp"
#include "tribo/control/config.hpp"
#include "tribo/dds/node.hpp"
#include "tribo/dds/participant.hpp"
#include "tribo/dds/topics.hpp"

namespace {
namespace fdds = eprosima::fastdds::dds;
using namespace tribo;

// The status helper thread wakes this often: about one full batch (TRIBO_STATUS_BATCH cycles) per wake at 1 kHz.
constexpr int kStatusPeriodMs = 15;

// One cycle's status, plain data so it can cross the lock-free queue (the IDL class is not trivially copyable).
struct StatusSample {
  std::uint32_t axis;
  std::uint64_t seq, state_seq;
  std::int64_t state_sample_time_ns, cycle_start_ns, sample_age_ns, compute_ns, plant_command_latency_ns,
      wake_latency_ns, plant_wake_latency_ns;
  double plant_cpu_time_ms, plant_rss_kib, plant_minor_faults;
  double setpoint_m, position_m, velocity_mps, pd_force_n, friction_estimate_n, command_n, c_hat, applied_force_n,
      true_friction_n;
  bool saturated, input_valid;
  std::uint64_t states_skipped, plant_commands_missed;
  std::uint32_t plant_fault_flags;
};

// Everything one axis keeps between cycles.
struct Axis {
  Axis(const control::AxisConfig& config, const ProfileSet& model) : core(config, model) {}
  control::AxisController core;
  msg::ActuatorCommand command;
  std::uint64_t command_seq = 0;
  std::uint64_t last_state_seq = 0;
  std::uint64_t states_skipped = 0;
  std::int64_t origin_ns = 0;
  bool have_origin = false;
};

class ControllerNode : public fdds::DataReaderListener {
 public:
  // Setup: one control core per axis, each with its axis's model profile.
  explicit ControllerNode(const Params& params) : reference_(control::reference_from(params)) {
    const control::AxisConfig config = control::axis_config_from(params);
    axes_.reserve(static_cast<std::size_t>(params.run.axes));
    for (int a = 0; a < params.run.axes; ++a) {
      axes_.emplace_back(config, controller_profile(params, static_cast<unsigned>(a)));
      axes_.back().command.axis(static_cast<std::uint32_t>(a));
    }
  }

  // Setup: registers each axis's instance and announces it disabled (zero force, seq 0). The first write of an
  // instance allocates its history slot inside Fast DDS; doing it here keeps that out of the cycle.
  void attach(fdds::DataWriter* command_writer) {
    command_writer_ = command_writer;
    for (auto& a : axes_) {
      command_writer_->register_instance(&a.command);
      a.command.seq(0);
      a.command.answers_seq(0);
      a.command.force_n(0.0);
      a.command.enable(false);
      command_writer_->write(&a.command);
    }
  }

  // RT: runs in the Fast DDS receive thread for every PlantState.
  // RT-safe: no allocation (fixed-size types, preallocated history), no locks of ours, no logging; the only
  // syscalls are clock reads and the DDS write.
  void on_data_available(fdds::DataReader* reader) override {
    const CycleAllocationScope count_allocations;
    while (reader->take_next_sample(&state_, &info_) == ReturnCode_t::RETCODE_OK) {
      if (!info_.valid_data || state_.axis() >= axes_.size()) continue;
      cycle(axes_[state_.axis()], tribo::now_ns());
    }
  }

  void on_requested_deadline_missed(fdds::DataReader*, const fdds::RequestedDeadlineMissedStatus&) override {
    deadline_misses_.fetch_add(1, std::memory_order_relaxed);
  }

  // Non-RT helper thread: drains the status queue into per-axis batches for the reliable status writer.
  void status_loop(fdds::DataWriter* writer) {
    make_thread_normal();
    std::vector<msg::ControllerStatusBatch> batches(axes_.size());
    for (std::size_t a = 0; a < batches.size(); ++a) {
      batches[a].axis(static_cast<std::uint32_t>(a));
      batches[a].count(0);
    }
    const msg::Scheme scheme = tribo::dds::to_msg(axes_.front().core.config().scheme);
    auto send = [&](msg::ControllerStatusBatch& b) {
      if (b.count() == 0) return;
      writer->write(&b);
      b.count(0);
    };
    StatusSample s{};
    bool more = true;
    while (more) {
      const bool stopping = stop_requested();
      std::size_t drained = 0;
      while (status_.pop(s)) {
        auto& b = batches[s.axis];
        fill(b.cycles()[b.count()], s, scheme);
        b.count(b.count() + 1);
        if (b.count() == TRIBO_STATUS_BATCH) send(b);
        ++drained;
      }
      for (auto& b : batches) send(b);
      more = !stopping || drained > 0;
      if (more) std::this_thread::sleep_for(std::chrono::milliseconds(kStatusPeriodMs));
    }
  }

  std::uint64_t cycles() const { return cycles_.load(std::memory_order_relaxed); }
  std::uint64_t deadline_misses() const { return deadline_misses_.load(std::memory_order_relaxed); }
  std::uint64_t status_dropped() const { return status_dropped_.load(std::memory_order_relaxed); }
  const control::AxisConfig& config() const { return axes_.front().core.config(); }

 private:
  void fill(msg::ControllerStatus& out, const StatusSample& s, msg::Scheme scheme) const {
    out.axis(s.axis);
    out.scheme(scheme);
    out.seq(s.seq);
    out.state_seq(s.state_seq);
    out.state_sample_time_ns(s.state_sample_time_ns);
    out.cycle_start_ns(s.cycle_start_ns);
    out.setpoint_m(s.setpoint_m);
    out.position_m(s.position_m);
    out.velocity_mps(s.velocity_mps);
    out.error_m(s.position_m - s.setpoint_m);
    out.pd_force_n(s.pd_force_n);
    out.friction_estimate_n(s.friction_estimate_n);
    out.command_n(s.command_n);
    out.c_hat(s.c_hat);
    out.applied_force_n(s.applied_force_n);
    out.true_friction_n(s.true_friction_n);
    out.saturated(s.saturated);
    out.input_valid(s.input_valid);
    out.sample_age_ns(s.sample_age_ns);
    out.compute_ns(s.compute_ns);
    out.plant_command_latency_ns(s.plant_command_latency_ns);
    out.states_skipped(s.states_skipped);
    out.status_dropped(status_dropped_.load(std::memory_order_relaxed));
    out.cycle_allocations(tribo::cycle_allocations());
    out.plant_commands_missed(s.plant_commands_missed);
    out.plant_fault_flags(s.plant_fault_flags);
    out.wake_latency_ns(s.wake_latency_ns);
    out.plant_wake_latency_ns(s.plant_wake_latency_ns);
    out.deadline_misses(deadline_misses_.load(std::memory_order_relaxed));
    out.cpu_time_ms(resources_.cpu_time_ms());
    out.rss_kib(resources_.rss_kib());
    out.minor_faults(resources_.minor_faults());
    out.plant_cpu_time_ms(s.plant_cpu_time_ms);
    out.plant_rss_kib(s.plant_rss_kib);
    out.plant_minor_faults(s.plant_minor_faults);
  }

  // RT-safe.
  void cycle(Axis& axis, std::int64_t start_ns) {
    if (!axis.have_origin) {
      axis.origin_ns = state_.sample_time_ns();
      axis.have_origin = true;
    } else if (state_.seq() > axis.last_state_seq + 1) {
      axis.states_skipped += state_.seq() - axis.last_state_seq - 1;
    }
    axis.last_state_seq = state_.seq();

    control::CycleInput in;
    in.seq = state_.seq();
    in.sample_time_ns = state_.sample_time_ns();
    in.position_m = state_.position_m();
    in.velocity_mps = state_.velocity_mps();
    in.applied_force_n = state_.applied_force_n();
    in.setpoint_m = reference_.at(static_cast<double>(state_.sample_time_ns() - axis.origin_ns) * 1e-9);
    const control::CycleOutput out = axis.core.step(in);

    axis.command.seq(++axis.command_seq);
    axis.command.answers_seq(state_.seq());
    axis.command.state_sample_time_ns(state_.sample_time_ns());
    axis.command.force_n(out.command_n);
    axis.command.enable(out.input_valid);
    command_writer_->write(&axis.command);
    const std::int64_t end_ns = tribo::now_ns();

    StatusSample s{};
    s.axis = state_.axis();
    s.seq = axis.command_seq;
    s.state_seq = state_.seq();
    s.state_sample_time_ns = state_.sample_time_ns();
    s.cycle_start_ns = start_ns;
    s.sample_age_ns = start_ns - state_.sample_time_ns();
    s.compute_ns = end_ns - start_ns;
    s.plant_command_latency_ns = state_.command_latency_ns();
    s.wake_latency_ns = start_ns - state_.publish_time_ns();
    s.plant_wake_latency_ns = state_.wake_latency_ns();
    s.plant_cpu_time_ms = state_.cpu_time_ms();
    s.plant_rss_kib = state_.rss_kib();
    s.plant_minor_faults = state_.minor_faults();
    s.setpoint_m = in.setpoint_m;
    s.position_m = in.position_m;
    s.velocity_mps = in.velocity_mps;
    s.pd_force_n = out.pd_force_n;
    s.friction_estimate_n = out.friction_estimate_n;
    s.command_n = out.command_n;
    s.c_hat = out.c_hat;
    s.applied_force_n = in.applied_force_n;
    s.true_friction_n = state_.true_friction_n();
    s.saturated = out.saturated;
    s.input_valid = out.input_valid;
    s.states_skipped = axis.states_skipped;
    s.plant_commands_missed = state_.commands_missed();
    s.plant_fault_flags = state_.fault_flags();
    if (!status_.push(s)) status_dropped_.fetch_add(1, std::memory_order_relaxed);
    cycles_.fetch_add(1, std::memory_order_relaxed);
  }

  std::vector<Axis> axes_;  // sized once at setup
  control::SquareWave reference_;
  fdds::DataWriter* command_writer_ = nullptr;
  msg::PlantState state_;
  fdds::SampleInfo info_;
  SpscQueue<StatusSample, 16384> status_;
  ResourceSampler resources_;
  std::atomic<std::uint64_t> cycles_{0};
  std::atomic<std::uint64_t> deadline_misses_{0};
  std::atomic<std::uint64_t> status_dropped_{0};
};

msg::ControllerConfig config_msg(const Params& p, const control::AxisConfig& c, unsigned axis) {
  msg::ControllerConfig m;
  m.axis(axis);
  m.scheme(tribo::dds::to_msg(c.scheme));
  m.kp_n_per_m(c.gains.kp_n_per_m);
  m.kd_n_s_per_m(c.gains.kd_n_s_per_m);
  m.observer_k(c.observer.k);
  m.observer_mu(c.observer.mu);
  m.mass_kg(c.observer.mass_kg);
  m.c_hat_initial(c.observer.c_hat_initial);
  m.force_limit_n(c.force_limit_n);
  m.reference_low_m(p.reference.low_m);
  m.reference_high_m(p.reference.high_m);
  m.reference_period_s(p.reference.period_s);
  return m;
}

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
    const RtRequest rt{params.rt.controller_priority, params.rt.controller_cpu, true};
    const RtOutcome outcome = apply_realtime(rt);
    tribo::dds::log_realtime_outcome(outcome, rt);
    install_stop_handlers();

    ControllerNode node(params);
    tribo::dds::Participant participant(params.run.domain_id,
                                        common.qos_file.empty() ? tribo::dds::default_qos_file() : common.qos_file,
                                        "tribo-controller");
    auto* config_writer = participant.writer(tribo::dds::kControllerConfigTopic, tribo::dds::kLatchedWriterProfile);
    auto* profile_writer = participant.writer(tribo::dds::kFrictionProfileTopic, tribo::dds::kLatchedWriterProfile);
    auto* status_writer = participant.writer(tribo::dds::kControllerStatusTopic, tribo::dds::kRecordWriterProfile);
    node.attach(participant.writer(tribo::dds::kActuatorCommandTopic, tribo::dds::kCyclicWriterProfile));
    for (int a = 0; a < params.run.axes; ++a) {
      msg::ControllerConfig cfg = config_msg(params, node.config(), static_cast<unsigned>(a));
      config_writer->write(&cfg);
      msg::FrictionProfile prof = tribo::dds::to_msg(controller_profile(params, static_cast<unsigned>(a)),
                                                     static_cast<unsigned>(a), msg::PROFILE_MODEL, std::nan(""));
      profile_writer->write(&prof);
    }

    std::thread status_thread([&] { node.status_loop(status_writer); });
    std::thread waitset_thread;
    if (params.rt.controller_wait == "listener") {
      participant.reader(tribo::dds::kPlantStateTopic, tribo::dds::kCyclicReaderProfile, &node);
    } else {
      // The listener only counts deadline misses; a thread of ours (SCHED_FIFO, inherited) runs the cycle when the
      // WaitSet reports data.
      fdds::DataReader* reader = participant.reader(tribo::dds::kPlantStateTopic, tribo::dds::kCyclicReaderProfile,
                                                    &node, fdds::StatusMask::requested_deadline_missed());
      reader->get_statuscondition().set_enabled_statuses(fdds::StatusMask::data_available());
      waitset_thread = std::thread([&node, reader] {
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
    spdlog::info("{} axes, scheme {}, Kp {} N/m, Kd {} N s/m, k {}, mu {}, force limit {} N; waiting for plant states",
                 params.run.axes, params.controller.scheme, params.controller.kp_n_per_m,
                 params.controller.kd_n_s_per_m, params.controller.k, params.controller.mu,
                 params.controller.force_limit_n);

    const std::int64_t end_ns = tribo::now_ns() + static_cast<std::int64_t>(duration_s * 1e9);
    while (!stop_requested() && (duration_s <= 0.0 || tribo::now_ns() < end_ns)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    request_stop();
    status_thread.join();
    if (waitset_thread.joinable()) waitset_thread.join();
    spdlog::info("stopped after {} cycles; {} deadline misses on PlantState; {} status samples dropped; {} heap "
                 "allocations inside cycles", node.cycles(), node.deadline_misses(), node.status_dropped(),
                 tribo::cycle_allocations());
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 0;
}
