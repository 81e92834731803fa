#include "controller_node.hpp"

#include <chrono>
#include <optional>

namespace tribo::controller_node {

// Non-RT (controller_node.hpp says where it runs).
void ControllerNode::status_loop(fdds::DataWriter* writer, fdds::DataWriter* config_writer, ConfigInbox& configs) {
  make_thread_normal();
  msg::ControllerStatusBatch batch;
  batch.machine(machine_);
  batch.ticks().reserve(TRIBO_STATUS_BATCH);
  batch.axes().reserve(TRIBO_STATUS_BATCH_AXES);
  std::vector<std::uint64_t> published_revision(axes_.size(), 0);
  std::vector<std::uint64_t> applied_revision(axes_.size(), 0);  // the newest the cycle applied
  std::vector<std::int64_t> published_origin(axes_.size(), 0);
  std::vector<ControllerState> shown_link(axes_.size(), ControllerState::waiting);
  auto send = [&] {
    if (batch.ticks().empty()) return;
    writer->write(&batch);
    batch.ticks().clear();
    batch.axes().clear();
  };
  TickRow t{};
  AxisRow r{};
  bool more = true;
  int rounds_after_stop = 0;
  constexpr int kStopDrainRounds = 20;
  // A monitor started first (tribo up) has matched the status on its side; on a busy host the writer's side can
  // follow some ms later, and what is written before is lost to it (the topic is volatile: the record began at the
  // controller's fifth tick, 2026-12-22). So the first ticks wait in the queue (4 s of them fit) until a reader has
  // matched, at most kHoldFirst after the first one came.
  constexpr auto kHoldFirst = std::chrono::milliseconds(250);
  bool holding = true;
  std::optional<std::chrono::steady_clock::time_point> first_tick;
  while (more) {
    const bool stopping = stop_requested();
    if (holding) {
      fdds::PublicationMatchedStatus matched;
      writer->get_publication_matched_status(matched);
      const auto now = std::chrono::steady_clock::now();
      if (!first_tick && link_.ticks.peek(t)) first_tick = now;
      holding = !stopping && matched.current_count == 0 && (!first_tick || now - *first_tick < kHoldFirst);
    }
    std::size_t drained = 0;
    while (!holding && link_.ticks.pop(t)) {
      const std::uint32_t axis_count = static_cast<std::uint32_t>(axes_.size());
      if (batch.ticks().size() == TRIBO_STATUS_BATCH || batch.axes().size() + axis_count > TRIBO_STATUS_BATCH_AXES) {
        send();
      }
      // What this thread knows of the tick: the process's counters and resources as of now.
      t.status_dropped = link_.status_dropped.load(std::memory_order_relaxed);
      t.cycle_allocations = tribo::cycle_allocations();
      t.deadline_misses = link_.deadline_misses.load(std::memory_order_relaxed);
      t.cpu_time_ms = helper_.resources.cpu_time_ms();
      t.rss_kib = helper_.resources.rss_kib();
      t.minor_faults = helper_.resources.minor_faults();
      t.controller_id = own_id_;
      batch.ticks().emplace_back();
      tribo::dds::fill(batch.ticks().back(), t);
      batch.ticks().back().axis_count(axis_count);
      for (std::uint32_t i = 0; i < axis_count && link_.rows.pop(r); ++i) {
        batch.axes().emplace_back();
        tribo::dds::fill(batch.axes().back(), r);
      }
      ++drained;
    }
    send();
    report_trips();
    report_refused_states();
    TuningChange applied;
    while (link_.applied.pop(applied)) {
      helper_.published_tuning[applied.axis] = applied.tuning;
      applied_revision[applied.axis] = applied.revision;
    }
    if (const std::uint64_t lost = link_.events_dropped.exchange(0, std::memory_order_relaxed)) {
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
                       control::scheme_name(helper_.published_tuning[i].scheme));
        }
        published_revision[i] = rev;
        published_origin[i] = origin;
      }
    }
    validate_requests(configs);
    // After a stop, what the cycle queued is written, but the cycle goes on answering a running plant until the
    // participant is deleted: a stop waits for the queue to empty or kStopDrainRounds rounds (0.3 s), never for
    // the plant to stop (a SIGTERM to a controller whose plant runs on hung here for good, 2026-12-22).
    if (stopping) ++rounds_after_stop;
    more = !stopping || (drained > 0 && rounds_after_stop < kStopDrainRounds);
    if (more) std::this_thread::sleep_for(std::chrono::milliseconds(kStatusPeriodMs));
  }
}

// Non-RT (controller_node.hpp says where it runs).
void ControllerNode::publish_config(fdds::DataWriter* writer, unsigned axis, std::uint64_t revision) {
  const control::Tuning t = helper_.published_tuning[axis];
  const control::AxisConfig& c = base_config_;
  msg::ControllerConfig m;
  m.machine(machine_);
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
  m.reference_low_m(config_.reference.levels.low_m);
  m.reference_high_m(config_.reference.levels.high_m);
  m.reference_period_s(config_.reference.levels.period_s);
  m.bumpless_step_n(c.output.bumpless_step_n);
  m.reference_origin_ns(axes_[axis]->origin_out_ns.load(std::memory_order_relaxed));
  writer->write(&m);
}

// Non-RT (controller_node.hpp says where it runs).
void ControllerNode::validate_requests(ConfigInbox& configs) {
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
    if (!link_.tunings.push(c)) spdlog::error("configuration request for axis {} dropped: queue full", c.axis);
  }
}

// Non-RT (controller_node.hpp says where it runs).
void ControllerNode::report_link(std::size_t i, Axis& a, ControllerState& shown) {
  const std::int64_t silent = a.loss_silence_ns.exchange(-1, std::memory_order_relaxed);
  if (silent >= 0) {
    spdlog::warn("axis {}: plant lost: no state for {:.2f} ms (watchdog); output zero", i, silent * 1e-6);
  }
  const std::int32_t enabled = a.enable_result.exchange(-1, std::memory_order_relaxed);
  if (enabled == static_cast<std::int32_t>(control::EnableResult::not_ready)) {
    spdlog::warn("axis {}: enable refused: the plant's samples are not consistent yet (need {} in a row)", i,
                 config_.controller.supervisor.consistent_samples);
  } else if (enabled == static_cast<std::int32_t>(control::EnableResult::outside_envelope)) {
    spdlog::warn("axis {}: enable refused: the axis is outside its envelope ({}); move it back inside first", i,
                 describe_outside(a.refused_fault.load(std::memory_order_relaxed),
                                  a.refused_value.load(std::memory_order_relaxed),
                                  a.refused_limit.load(std::memory_order_relaxed)));
  } else if (enabled == static_cast<std::int32_t>(control::EnableResult::enabled)) {
    spdlog::info("axis {}: enabled by the operator", i);
  }
  const ControllerState link = a.link.load(std::memory_order_relaxed);
  if (link == shown) return;
  const std::uint32_t f = a.faults.load(std::memory_order_relaxed);
  switch (link) {
    case ControllerState::active:
      if (standby_ && shown == ControllerState::standby) {
        spdlog::warn("axis {}: failover: the plant applies this standby's commands now (the active controller "
                     "stopped writing); an expected takeover, driving the plant", i);
      } else {
        spdlog::info("axis {}: driving the plant", i);
      }
      break;
    case ControllerState::standby: spdlog::info("axis {}: hot standby, observer warm", i); break;
    case ControllerState::latched:
      spdlog::warn("axis {}: LATCHED, zero force ({}); `tribo enable controller` takes the plant that is writing "
                   "now", i, control::fault_names(f));
      break;
    default: spdlog::info("axis {}: waiting for consistent plant samples", i); break;
  }
  shown = link;
}

// Non-RT (controller_node.hpp says where it runs).
std::string ControllerNode::describe_outside(std::uint32_t fault, double value, double limit) {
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

// Non-RT (controller_node.hpp says where it runs).
void ControllerNode::report_refused_states() {
  const std::int64_t now = tribo::now_ns();
  if (now - helper_.refusals_shown_ns < 1'000'000'000) return;
  const std::uint64_t other = link_.other_machine.load(std::memory_order_relaxed);
  if (other != helper_.other_shown || link_.states_refused.load(std::memory_order_relaxed) != helper_.refused_shown) {
    helper_.refusals_shown_ns = now;
  }
  if (other != helper_.other_shown) {
    spdlog::error("{} states of machine {} ignored ({} so far): this controller serves machine {} (run.machine)",
                  other - helper_.other_shown, link_.last_other_machine.load(std::memory_order_relaxed), other, machine_);
    helper_.other_shown = other;
  }
  const std::uint64_t refused = link_.states_refused.load(std::memory_order_relaxed);
  if (refused != helper_.refused_shown) {
    spdlog::error("{} states of machine {} with {} axes refused ({} so far): this controller serves {} axes "
                  "(run.axes); no command answers them, so the plant's watchdog zeroes its force and this "
                  "controller's latches every driven axis", refused - helper_.refused_shown, machine_,
                  link_.last_refused_axes.load(std::memory_order_relaxed), refused, axes_.size());
    helper_.refused_shown = refused;
  }
}

// Non-RT (controller_node.hpp says where it runs).
void ControllerNode::report_trips() {
  TripEvent t{};
  while (link_.trips.pop(t)) {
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
                    helper_.describe_writer ? helper_.describe_writer(t.writer) : fmt::format("writer {:016x}", t.writer));
    }
  }
}

}  // namespace tribo::controller_node
