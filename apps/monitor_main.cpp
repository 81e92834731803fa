// tribo-monitor: records every controller tick (ControllerStatusBatch) loss-free (reliable, keep all) into record.csv,
// and every sample it takes into record.mcap (mcap_recorder.hpp), shows a live status line, and writes the report
// (summary.json, plots) when the run ends. Nothing in the loop waits for it.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "process.hpp"
#include "listeners.hpp"

namespace {
using namespace tribo::monitor_node;

std::string host_name() {
  char name[256] = "localhost";
  gethostname(name, sizeof name - 1);
  return name;
}
}  // namespace

int main(int argc, char** argv) {
  tribo::apps::Process process("monitor",
      "tribo-monitor: records every controller cycle, shows live status, writes the report");
  CLI::App& app = process.app();
  const tribo::dds::CommonOptions& common = process.common();
  double duration_s = 0.0;
  std::string out_dir;
  bool no_report = false;
  bool raw_topics = false;
  app.add_option("--duration", duration_s, "stop after this many seconds (0: until SIGINT/SIGTERM)");
  std::string runs_dir;
  auto* out_opt = app.add_option("--out", out_dir, "run directory (default: run.out_dir)");
  app.add_option("--runs", runs_dir,
                 "record into a new directory under this one, named by the start time (UTC), with 'latest' linked "
                 "to it: a restarted monitor never overwrites a record (the systemd unit's choice)")
      ->excludes(out_opt);
  app.add_flag("--no-report", no_report, "record only; `tribo report DIR` writes the report later");
  app.add_flag("--raw-topics", raw_topics,
               "also log the 1 kHz MachineState and MachineCommand streams (plant_state.csv, command.csv); each "
               "extra reader makes the plant and the controller send every sample twice");
  return process.run(argc, argv, [&](const Params& params) {
    if (!runs_dir.empty()) out_dir = new_run_dir(runs_dir);
    if (out_dir.empty()) out_dir = params.run.out_dir;
    std::filesystem::create_directories(out_dir);
    const RtRequest rt = tribo::apps::monitor_realtime(params.rt);
    tribo::dds::log_realtime_outcome(apply_realtime(rt), rt);
    std::ofstream(std::filesystem::path(out_dir) / "params.yaml") << params_to_yaml(params);

    const std::filesystem::path out_path(out_dir);
    // The live view (Foxglove WebSocket): a port taken does not stop the recording.
    // With DDS-Security the live view, which has none, serves this host only: it must not hand the network what
    // the domain protects.
    std::optional<LiveServer> live;
    const bool secure = tribo::dds::security_for(common, "monitor").enabled();
    if (params.run.live.foxglove_port > 0) {
      try {
        live.emplace(params.run.live.foxglove_port, secure,
                     std::vector<LiveChannel>{live_channel<msg::ControllerStatusBatch>(tribo::dds::kControllerStatusTopic),
                                              live_channel<msg::MachineState>(tribo::dds::kMachineStateTopic),
                                              live_channel<msg::MachineCommand>(tribo::dds::kMachineCommandTopic),
                                              live_channel<msg::FrictionProfile>(tribo::dds::kFrictionProfileTopic),
                                              live_channel<msg::ControllerConfig>(tribo::dds::kControllerConfigTopic)},
                     kTriboIdl);
        spdlog::info("live view: open ws://{}:{} in Foxglove (Open connection, Foxglove WebSocket){}",
                     secure ? std::string("127.0.0.1") : host_name(),
                     params.run.live.foxglove_port,
                     raw_topics ? "" : "; the plant's state and the commands only with --raw-topics");
      } catch (const std::exception& e) {
        spdlog::warn("{}: recording without it", e.what());
      }
    }
    // Every sample taken goes to record.mcap as well (closed after the last listener, or by its destructor).
    McapRecorder mcap((out_path / "record.mcap").string(), live ? &*live : nullptr);
    const auto machine = static_cast<std::uint32_t>(params.run.machine);
    Recorder recorder((out_path / "record.csv").string(), &mcap, machine);
    LatchedState latched(&mcap, machine);
    std::optional<TopicLog<msg::MachineState>> state_log;
    std::optional<TopicLog<msg::MachineCommand>> command_log;
    if (raw_topics) {
      state_log.emplace((out_path / "plant_state.csv").string(), kMachineStateHeader, format_state, &mcap, state_time,
                        machine);
      command_log.emplace((out_path / "command.csv").string(), kCommandHeader, format_command, &mcap, command_time,
                          machine);
    }
    std::thread writer_thread([&] { recorder.write_loop(); });
    // Whatever happens below, the rows received so far reach the file.
    struct FinishRecording {
      Recorder& recorder;
      std::thread& thread;
      ~FinishRecording() {
        recorder.finish();
        if (thread.joinable()) thread.join();
      }
    } finish_recording{recorder, writer_thread};
    {
      tribo::dds::Participant participant(params.run.domain_id, params.run.network,
                                          common.qos_file.empty() ? tribo::dds::default_qos_file() : common.qos_file,
                                          "tribo-monitor", tribo::dds::security_for(common, "monitor"));
      participant.reader(machine, tribo::dds::kFrictionProfileTopic, tribo::dds::kLatchedReaderProfile, &latched);
      participant.reader(machine, tribo::dds::kControllerConfigTopic, tribo::dds::kLatchedReaderProfile, &latched);
      fdds::DataReader* status_reader =
          participant.reader(machine, tribo::dds::kControllerStatusTopic, tribo::dds::kRecordReaderProfile, &recorder);
      if (raw_topics) {
        participant.reader(machine, tribo::dds::kMachineStateTopic, tribo::dds::kCyclicReaderProfile, &*state_log);
        participant.reader(machine, tribo::dds::kMachineCommandTopic, tribo::dds::kCommandReaderProfile, &*command_log);
      }
      spdlog::info("recording machine {} into {}", machine, out_dir);

      // Under systemd: ready once a controller's status matched; fed while this loop runs.
      CycleLiveness loop;
      const tribo::dds::ServiceNotifier service(
          loop,
          [status_reader] {
            fdds::SubscriptionMatchedStatus s;
            return status_reader->get_subscription_matched_status(s) == ReturnCode_t::RETCODE_OK &&
                   s.current_count > 0;
          },
          "waiting for a controller's status", "recording into " + out_dir);
      const bool tty = isatty(STDERR_FILENO) != 0;
      const std::int64_t start_ns = tribo::now_ns();
      std::int64_t next_line_ns = start_ns;
      while (!stop_requested() && (duration_s <= 0.0 || tribo::now_ns() - start_ns < duration_s * 1e9)) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
        loop.beat();
        if (raw_topics) {
          state_log->flush();
          command_log->flush();
        }
        if (tribo::now_ns() < next_line_ns) continue;
        next_line_ns += tty ? 250'000'000 : 2'000'000'000;
        monitor::RecordRow r;
        std::uint64_t lost = 0;
        if (!recorder.last(r, lost)) continue;
        std::fprintf(stderr, "%st=%7.2f s  scheme=%-10s c^=%9.4f  error=%+9.5f m  F^=%+8.2f N  misses=%llu  "
                     "recorded=%llu lost=%llu%s",
                     tty ? "\r" : "", r.time_s, tribo::scheme_name(r.scheme), r.c_hat, r.error_m, r.friction_estimate_n,
                     static_cast<unsigned long long>(r.plant_commands_missed),
                     static_cast<unsigned long long>(recorder.rows()), static_cast<unsigned long long>(lost),
                     tty ? "" : "\n");
      }
      if (tty) std::fprintf(stderr, "\n");
      // Participant goes out of scope here: no more samples after this point.
    }
    recorder.finish();
    writer_thread.join();
    mcap.close();
    spdlog::info("recorded {} samples into {}/record.mcap", mcap.messages(), out_dir);
    if (live) {
      const LiveServer::Counts n = live->counts();
      spdlog::info("live view: {} clients, {} frames sent, {} dropped (clients reading too slowly), {} bad requests",
                   n.clients, n.frames_sent, n.frames_dropped, n.bad_requests);
    }
    monitor::RunInfo info = latched.info();
    info.kind = "live";
    if (live) {
      const LiveServer::Counts n = live->counts();
      info.live_view = {{"clients", n.clients}, {"frames_sent", n.frames_sent}, {"frames_dropped", n.frames_dropped},
                        {"bad_requests", n.bad_requests}};
    }
    if (raw_topics) {
      state_log->flush();
      command_log->flush();
      info.streams = {{"machine_state", state_log->counts()}, {"machine_command", command_log->counts()}};
    }
    monitor::write_run_info(out_dir, info);
    spdlog::info("recorded {} cycles into {}/record.csv", recorder.rows(), out_dir);
    if (recorder.rows() == 0) {
      spdlog::warn("nothing was recorded: is a controller running on domain {}?", params.run.domain_id);
      return 2;
    }
    if (!no_report) {
      const auto summary = monitor::write_report(out_dir);
      std::printf("%s", monitor::summary_table(summary).c_str());
      std::printf("record: %llu samples, %llu lost; report: %s/summary.json\n",
                  static_cast<unsigned long long>(summary["record"]["samples_recorded"].get<std::uint64_t>()),
                  static_cast<unsigned long long>(summary["record"]["samples_lost"].get<std::uint64_t>()),
                  out_dir.c_str());
    }
    return 0;
  });
}
