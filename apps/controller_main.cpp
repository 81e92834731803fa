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
#include <fastdds/dds/core/condition/WaitSet.hpp>

#include <thread>

#include "process.hpp"
#include "controller_node.hpp"

namespace {
using namespace tribo::controller_node;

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
      if (info_.valid_data && config_.machine() == node_.machine()) {
        node_.follow_origin(config_.axis(), config_.reference_origin_ns());
      }
    }
  }

 private:
  ControllerNode& node_;
  msg::ControllerConfig config_;
  fdds::SampleInfo info_;
};

}  // namespace

int main(int argc, char** argv) {
  tribo::apps::Process process("controller",
      "tribo-controller: PD + friction observer + compensation at the plant's rate, over DDS");
  CLI::App& app = process.app();
  const tribo::dds::CommonOptions& common = process.common();
  double duration_s = 0.0;
  app.add_option("--duration", duration_s, "stop after this many seconds (0: until SIGINT/SIGTERM)");
  return process.run(argc, argv, [&](const Params& params) {
    // SCHED_FIFO after the DDS set-up (common/rt.hpp): memory lock and CPU now.
    const RtRequest rt = tribo::apps::controller_realtime(params.rt);
    RtOutcome outcome = apply_realtime(rt);

    const auto machine = static_cast<std::uint32_t>(params.run.machine);
    tribo::dds::RequestInbox requests(machine, static_cast<unsigned>(params.run.axes), msg::TARGET_CONTROLLER);
    ConfigInbox configs(machine);
    NodeConfig node_config{params.controller, params.reference, params.rt.period_s, machine, {}};
    for (int a = 0; a < params.run.axes; ++a) {
      node_config.models.push_back(controller_profile(params, static_cast<unsigned>(a)));
    }
    ControllerNode node(node_config, requests);
    // A standby's listeners, before the participant: Fast DDS may call them until the participant is gone, so they
    // must outlive it (declared after it, they were destroyed first, and a standby's stop corrupted the heap:
    // "free(): corrupted unsorted chunks", found by tribo soak, 2026-12-22).
    ActiveConfigReader active_config(node);
    ActiveStatusReader active_status(node);
    tribo::dds::Participant participant(params.run.domain_id, params.run.network,
                                        common.qos_file.empty() ? tribo::dds::default_qos_file() : common.qos_file,
                                        "tribo-controller",
                                        tribo::dds::security_for(common, params.controller.session.standby() ? "standby" : "controller"));
    node.set_writer_names([&participant](std::uint64_t id) { return participant.describe_writer(id); });
    node.trust(participant.announced_writers());
    const bool active = !params.controller.session.standby();
    // The standby publishes neither configuration nor model profile: the active controller owns those topics.
    auto* config_writer =
        active ? participant.writer(tribo::dds::kControllerConfigTopic, tribo::dds::kLatchedWriterProfile) : nullptr;
    auto* status_writer = participant.writer(tribo::dds::kControllerStatusTopic, tribo::dds::kRecordWriterProfile);
    // Announced as this machine's controller (active or standby alike): a plant obeys no other writer.
    fdds::DataWriter* command_writer = participant.writer(
        tribo::dds::kMachineCommandTopic, tribo::dds::kCommandWriterProfile, nullptr,
        tribo::dds::controller_announcement(static_cast<std::uint32_t>(params.run.machine)));
    node.attach(command_writer);
    if (active) {
      auto* profile_writer = participant.writer(tribo::dds::kFrictionProfileTopic, tribo::dds::kLatchedWriterProfile);
      for (int a = 0; a < params.run.axes; ++a) {
        node.publish_config(config_writer, static_cast<unsigned>(a), 0);
        msg::FrictionProfile prof = tribo::dds::to_msg(node_config.models[static_cast<std::size_t>(a)], machine,
                                                       static_cast<unsigned>(a), msg::PROFILE_MODEL, std::nan(""));
        profile_writer->write(&prof);
      }
    }
    if (!active) {
      participant.reader(machine, tribo::dds::kControllerConfigTopic, tribo::dds::kLatchedReaderProfile,
                         &active_config);
      participant.reader(machine, tribo::dds::kControllerStatusTopic, tribo::dds::kSampledReaderProfile,
                         &active_status);
    }
    participant.reader(tribo::dds::kOperatorRequestTopic, tribo::dds::kRequestReaderProfile, &requests);
    participant.reader(tribo::dds::kConfigRequestTopic, tribo::dds::kRequestReaderProfile, &configs);

    std::thread status_thread([&] { node.status_loop(status_writer, config_writer, configs); });
    std::thread waitset_thread;
    fdds::DataReader* state_reader = nullptr;
    if (params.rt.controller_wait == ControllerWait::listener) {
      state_reader = participant.reader(machine, tribo::dds::kMachineStateTopic, tribo::dds::kCyclicReaderProfile,
                                        &node, fdds::StatusMask::data_available());
    } else {
      // No listener: a thread of ours (SCHED_FIFO, inherited) runs the cycle when the WaitSet reports data.
      fdds::DataReader* reader = participant.reader(machine, tribo::dds::kMachineStateTopic,
                                                    tribo::dds::kCyclicReaderProfile, nullptr,
                                                    fdds::StatusMask::none());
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
    const control::AxisConfig& core = params.controller.axis;
    spdlog::info("{} axes, {} controller, scheme {}, Kp {} N/m, Kd {} N s/m, k {}, mu {}, force limit {} N; start {}, "
                 "on plant loss {}; waiting for plant states", params.run.axes,
                 param::choice_name(params.controller.session.role), param::choice_name(core.scheme),
                 core.gains.kp_n_per_m, core.gains.kd_n_s_per_m, core.estimator.observer.k, core.estimator.observer.mu,
                 core.output.force_limit_n, param::choice_name(params.controller.supervisor.start),
                 param::choice_name(params.controller.supervisor.plant_loss));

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
        params.controller.session.standby() ? "matched a plant; standing by" : "matched a plant; its log says whether it drives");
    const std::int64_t end_ns = tribo::now_ns() + static_cast<std::int64_t>(duration_s * 1e9);
    // A plant's state writer matched, but its states never came: this reader takes machine M's only (every reader of
    // a machine is filtered), so the plant is most likely another machine's. Said once.
    std::int64_t matched_ns = 0;
    bool said_silent = false;
    while (!stop_requested() && (duration_s <= 0.0 || tribo::now_ns() < end_ns)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      fdds::SubscriptionMatchedStatus in;
      if (said_silent || state_reader->get_subscription_matched_status(in) != ReturnCode_t::RETCODE_OK) continue;
      if (in.current_count == 0 || node.heard_a_plant()) {
        matched_ns = 0;
        continue;
      }
      if (matched_ns == 0) matched_ns = tribo::now_ns();
      if (tribo::now_ns() - matched_ns < 1'000'000'000) continue;
      spdlog::error("a plant's state writer matched 1 s ago, but no state of machine {} came: is the plant another "
                    "machine's (its run.machine)? This controller serves machine {} (run.machine)", machine, machine);
      said_silent = true;
    }
    request_stop();
    status_thread.join();
    watchdog_thread.join();
    if (waitset_thread.joinable()) waitset_thread.join();
    demote_threads();  // the teardown runs below the loops still running on this CPU
    spdlog::info("stopped after {} cycles; {} deadline misses on MachineState; {} status ticks dropped; {} commands "
                 "not sent while the plant watchdog wrote its safe command; {} heap allocations inside cycles",
                 node.cycles(), node.deadline_misses(), node.status_dropped(), node.commands_deferred(),
                 tribo::cycle_allocations());
    return 0;
  });
}
