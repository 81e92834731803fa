#include "controller_node.hpp"

namespace tribo::controller_node {

// RT-safe (controller_node.hpp says how).
void ControllerNode::on_data_available(fdds::DataReader* reader) {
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

// RT-safe (controller_node.hpp says how).
void ControllerNode::watchdog_loop() {
  pthread_setname_np(pthread_self(), "tribo-watchdog");
  while (!stop_requested()) {
    liveness_.beat();
    // At most 100 ms of sleep at a time: the first state of a lockstep plant can lengthen the deadline a hundredfold,
    // and a sleep begun under the old one should not outlast it.
    const std::int64_t deadline_ns = deadline_ns_.load(std::memory_order_relaxed);
    std::int64_t due = tribo::now_ns() + std::min<std::int64_t>(deadline_ns, 100'000'000);
    const std::int64_t last = last_arrival_ns_.load(std::memory_order_relaxed);
    if (last != 0) due = std::min(due, std::max(last, deadline_counted_ns_) + deadline_ns);
    sleep_until_ns(due);
    const std::int64_t now = tribo::now_ns();
    const std::int64_t newest = last_arrival_ns_.load(std::memory_order_relaxed);
    if (newest == 0 || now - std::max(newest, deadline_counted_ns_) < deadline_ns_.load(std::memory_order_relaxed)) {
      continue;
    }
    deadline_counted_ns_ = now;
    deadline_misses_.fetch_add(1, std::memory_order_relaxed);
    on_silence(now);
  }
}

// RT-safe (controller_node.hpp says how).
void ControllerNode::on_silence(std::int64_t now) {
  const std::int64_t silent_ns = now - last_arrival_ns_.load(std::memory_order_relaxed);
  if (silent_ns <= loss_ns_.load(std::memory_order_relaxed)) return;
  bool lost = false;
  for (auto& a : axes_) {
    if (!a->driving.load(std::memory_order_relaxed)) continue;
    a->driving.store(false, std::memory_order_relaxed);
    a->loss_pending.store(true, std::memory_order_relaxed);
    a->loss_silence_ns.store(silent_ns, std::memory_order_relaxed);
    lost = true;
  }
  if (!lost) return;
  // The cycle may have come back since the silence was measured: whoever claims the writer numbers and writes its
  // command whole, so the plant never sees this writer's sequence regress. The cycle holding it means the plant
  // is answering again, and its command replaces this one.
  if (!claim_writer()) return;
  safe_command_.seq(++command_seq_);
  safe_command_.answers_seq(last_state_seq_.load(std::memory_order_relaxed));
  command_writer_->write(&safe_command_);  // every axis: zero force, disabled
  release_writer();
}

// Lockstep only: sleeps 100 us at a time, until `give_up_ns` at most.
void ControllerNode::wait_for_status_room(std::int64_t give_up_ns) {
  const std::size_t low = ticks_.capacity() / 2;
  while ((ticks_.free_slots() < low || rows_.free_slots() < rows_.capacity() / 2) && tribo::now_ns() < give_up_ns) {
    sleep_until_ns(tribo::now_ns() + 100'000);
  }
}

// RT-safe (controller_node.hpp says how).
void ControllerNode::tick(std::int64_t start_ns, std::uint64_t source) {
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
  // The plant's clock sets the watchdog's tick (idl/tribo.idl, PlantClock); a state without one counts a period.
  const std::int64_t tick_ns = state_.tick_timeout_ns() > 0 ? state_.tick_timeout_ns() : period_ns_;
  if (tick_ns != loss_ns_.load(std::memory_order_relaxed)) {
    loss_ns_.store(tick_ns, std::memory_order_relaxed);
    deadline_ns_.store(kDeadlinePeriods * tick_ns, std::memory_order_relaxed);
  }
  // Lockstep: the plant's clock is the only clock of the loop, so the supervisor's arrival gaps are counted in it
  // (a host's stall between two ticks is no gap of the plant's).
  lockstep_ = state_.clock() == msg::PLANT_CLOCK_LOCKSTEP;
  if (lockstep_) wait_for_status_room(start_ns + tick_ns / 4);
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
  // The plant watchdog is writing its safe command (it measured a silence just before this state came): this
  // tick's command is not sent, and counted; waiting for the watchdog could spin forever on a shared CPU. The plant
  // sees one period without an answer.
  if (claim_writer()) {
    command_.seq(++command_seq_);
    command_.answers_seq(state_.seq());
    command_.state_sample_time_ns(state_.sample_time_ns());
    command_writer_->write(&command_);
    release_writer();
  } else {
    commands_deferred_.fetch_add(1, std::memory_order_relaxed);
  }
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

// RT-safe (controller_node.hpp says how).
bool ControllerNode::step_axis(std::uint32_t i, std::int64_t start_ns, std::uint64_t source, bool disable, bool enable) {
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
  sample.arrival_ns = lockstep_ ? state_.sample_time_ns() : start_ns;
  sample.position_m = in_state.position_m();
  sample.velocity_mps = in_state.velocity_mps();
  sample.applied_force_n = in_state.applied_force_n();
  sample.command_source = in_state.command_source();
  sample.command_source_is_peer = announced_ != nullptr && sample.command_source != 0 &&
                                  announced_->trust(sample.command_source, machine_) == WriterTrust::controller;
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

}  // namespace tribo::controller_node
