#include "controller_node.hpp"

namespace tribo::controller_node {

// RT-safe (controller_node.hpp says how).
void ControllerNode::on_data_available(fdds::DataReader* reader) {
  const CycleAllocationScope count_allocations;
  liveness_.enter(tribo::now_ns());
  TuningChange change;
  while (link_.tunings.pop(change)) {
    Axis& a = *axes_[change.axis];
    change.revision = a.session.retune(change.tuning);
    // The helper publishes what the cycle applied, tuning and revision together, from this copy: it never reads
    // the core the cycle changes.
    if (!link_.applied.push(change)) link_.events_dropped.fetch_add(1, std::memory_order_relaxed);
  }
  while (reader->take_next_sample(&cycle_.state, &cycle_.info) == ReturnCode_t::RETCODE_OK) {
    if (cycle_.info.valid_data) tick(tribo::now_ns(), tribo::dds::writer_id(cycle_.info.publication_handle));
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
    const std::int64_t deadline_ns = link_.deadline_ns.load(std::memory_order_relaxed);
    std::int64_t due = tribo::now_ns() + std::min<std::int64_t>(deadline_ns, 100'000'000);
    const std::int64_t last = link_.last_arrival_ns.load(std::memory_order_relaxed);
    if (last != 0) due = std::min(due, std::max(last, watchdog_.deadline_counted_ns) + deadline_ns);
    sleep_until_ns(due);
    const std::int64_t now = tribo::now_ns();
    const std::int64_t newest = link_.last_arrival_ns.load(std::memory_order_relaxed);
    if (newest == 0 || now - std::max(newest, watchdog_.deadline_counted_ns) < link_.deadline_ns.load(std::memory_order_relaxed)) {
      continue;
    }
    watchdog_.deadline_counted_ns = now;
    link_.deadline_misses.fetch_add(1, std::memory_order_relaxed);
    on_silence(now);
  }
}

// RT-safe (controller_node.hpp says how).
void ControllerNode::on_silence(std::int64_t now) {
  const std::int64_t silent_ns = now - link_.last_arrival_ns.load(std::memory_order_relaxed);
  if (silent_ns <= link_.loss_ns.load(std::memory_order_relaxed)) return;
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
  watchdog_.safe_command.seq(++command_seq_);
  watchdog_.safe_command.answers_seq(link_.last_state_seq.load(std::memory_order_relaxed));
  command_writer_->write(&watchdog_.safe_command);  // every axis: zero force, disabled
  release_writer();
}

// Lockstep only: sleeps 100 us at a time, until `give_up_ns` at most.
void ControllerNode::wait_for_status_room(std::int64_t give_up_ns) {
  const std::size_t low = link_.ticks.capacity() / 2;
  while ((link_.ticks.free_slots() < low || link_.rows.free_slots() < link_.rows.capacity() / 2) && tribo::now_ns() < give_up_ns) {
    sleep_until_ns(tribo::now_ns() + 100'000);
  }
}

// RT-safe (controller_node.hpp says how).
void ControllerNode::tick(std::int64_t start_ns, std::uint64_t source) {
  if (cycle_.state.machine() != machine_) {
    link_.last_other_machine.store(cycle_.state.machine(), std::memory_order_relaxed);
    link_.other_machine.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  if (cycle_.state.axes().size() != axes_.size()) {
    link_.last_refused_axes.store(static_cast<std::uint32_t>(cycle_.state.axes().size()), std::memory_order_relaxed);
    link_.states_refused.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  link_.last_arrival_ns.store(start_ns, std::memory_order_relaxed);
  // The plant's clock sets the watchdog's tick (idl/tribo.idl, PlantClock); a state without one counts a period.
  const std::int64_t tick_ns = cycle_.state.tick_timeout_ns() > 0 ? cycle_.state.tick_timeout_ns() : period_ns_;
  if (tick_ns != link_.loss_ns.load(std::memory_order_relaxed)) {
    link_.loss_ns.store(tick_ns, std::memory_order_relaxed);
    link_.deadline_ns.store(kDeadlinePeriods * tick_ns, std::memory_order_relaxed);
  }
  // Lockstep: the plant's clock is the only clock of the loop, so the supervisor's arrival gaps are counted in it
  // (a host's stall between two ticks is no gap of the plant's).
  cycle_.lockstep = cycle_.state.clock() == msg::PLANT_CLOCK_LOCKSTEP;
  if (cycle_.lockstep) wait_for_status_room(start_ns + tick_ns / 4);
  const std::uint64_t last_seq = link_.last_state_seq.load(std::memory_order_relaxed);
  if (last_seq != 0 && cycle_.state.seq() > last_seq + 1) cycle_.states_skipped += cycle_.state.seq() - last_seq - 1;
  link_.last_state_seq.store(cycle_.state.seq(), std::memory_order_relaxed);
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
    cycle_.command.seq(++command_seq_);
    cycle_.command.answers_seq(cycle_.state.seq());
    cycle_.command.state_sample_time_ns(cycle_.state.sample_time_ns());
    command_writer_->write(&cycle_.command);
    release_writer();
  } else {
    link_.commands_deferred.fetch_add(1, std::memory_order_relaxed);
  }
  const std::int64_t end_ns = tribo::now_ns();
  link_.cycles.fetch_add(1, std::memory_order_relaxed);
  if (!record) return;

  // The tick's rows, then the tick (the helper reads the tick, then takes its rows): whole ticks or none. A
  // dropped tick still takes its seq, so the record shows the gap.
  const std::uint64_t seq = ++cycle_.tick_seq;
  if (link_.ticks.free_slots() == 0 || link_.rows.free_slots() < axes_.size()) {
    link_.status_dropped.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  for (std::uint32_t i = 0; i < axes_.size(); ++i) link_.rows.push(cycle_.rows_out[i]);
  TickRow t;  // the process's counters and resources are the helper's to add
  t.seq = seq;
  t.state_seq = cycle_.state.seq();
  t.states_skipped = cycle_.states_skipped;
  t.states_refused = link_.states_refused.load(std::memory_order_relaxed);
  t.state_sample_time_ns = cycle_.state.sample_time_ns();
  t.cycle_start_ns = start_ns;
  t.sample_age_ns = start_ns - cycle_.state.sample_time_ns();
  t.compute_ns = end_ns - start_ns;
  t.wake_latency_ns = start_ns - cycle_.state.publish_time_ns();
  t.plant_wake_latency_ns = cycle_.state.wake_latency_ns();
  t.plant_cpu_time_ms = cycle_.state.cpu_time_ms();
  t.plant_rss_kib = cycle_.state.rss_kib();
  t.plant_minor_faults = cycle_.state.minor_faults();
  link_.ticks.push(t);
}

// RT-safe (controller_node.hpp says how).
bool ControllerNode::step_axis(std::uint32_t i, std::int64_t start_ns, std::uint64_t source, bool disable, bool enable) {
  Axis& axis = *axes_[i];
  const msg::AxisState& in_state = cycle_.state.axes()[i];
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
  sample.seq = cycle_.state.seq();
  sample.sample_time_ns = cycle_.state.sample_time_ns();
  sample.arrival_ns = cycle_.lockstep ? cycle_.state.sample_time_ns() : start_ns;
  sample.position_m = in_state.position_m();
  sample.velocity_mps = in_state.velocity_mps();
  sample.applied_force_n = in_state.applied_force_n();
  sample.command_source = in_state.command_source();
  sample.command_source_is_peer = announced_ != nullptr && sample.command_source != 0 &&
                                  announced_->trust(sample.command_source, machine_) == WriterTrust::controller;
  sample.followed_origin_ns = axis.origin_in_ns.load(std::memory_order_relaxed);
  sample.followed_c_hat = axis.c_hat_in.load(std::memory_order_relaxed);
  sample.true_friction_n = in_state.true_friction_n();
  sample.true_position_m = in_state.true_position_m();
  sample.command_latency_ns = in_state.command_latency_ns();
  sample.commands_missed = in_state.commands_missed();
  sample.plant_fault_flags = in_state.fault_flags();
  const control::SessionStep r = axis.session.step(sample);
  const control::CycleInput& in = r.in;
  const control::CycleOutput& out = r.out;
  if (r.origin_changed) axis.origin_out_ns.store(axis.session.origin_ns(), std::memory_order_relaxed);
  if (r.trip != 0) {
    const TripEvent t{i, r.trip, r.envelope.value, r.envelope.limit, in.position_m, in.velocity_mps,
                      in.setpoint_m, sample.command_source, cycle_.state.seq()};
    if (!link_.trips.push(t)) link_.events_dropped.fetch_add(1, std::memory_order_relaxed);
  }
  axis.driving.store(r.drive, std::memory_order_relaxed);
  msg::AxisCommand& command = cycle_.command.axes()[i];
  command.force_n(out.command_n);
  command.enable(r.enable);

  axis.link.store(r.row.state, std::memory_order_relaxed);
  axis.faults.store(r.row.faults, std::memory_order_relaxed);
  cycle_.rows_out[i] = r.row;
  return r.in_control;
}

}  // namespace tribo::controller_node
