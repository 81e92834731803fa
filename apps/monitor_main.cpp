// tribo-monitor: records every controller tick (ControllerStatusBatch) loss-free (reliable, keep all) into record.csv,
// and every sample it takes into record.mcap (mcap_recorder.hpp), shows a live status line, and writes the report
// (summary.json, plots) when the run ends; of one machine, or of several (--machines), a record each
// (machine_record.hpp). Nothing in the loop waits for it.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "process.hpp"
#include "machine_record.hpp"

namespace {
using namespace tribo::monitor_node;

std::string host_name() {
  char name[256] = "localhost";
  gethostname(name, sizeof name - 1);
  return name;
}

// The live line: the last row of each machine's record.
std::string status_line(const std::vector<std::unique_ptr<MachineRecord>>& records) {
  std::string line;
  for (const auto& record : records) {
    monitor::RecordRow r;
    std::uint64_t lost = 0;
    if (!record->recorder().last(r, lost)) continue;
    const auto rows = static_cast<unsigned long long>(record->recorder().rows());
    char text[256];
    if (records.size() == 1) {
      std::snprintf(text, sizeof text, "t=%7.2f s  scheme=%-10s c^=%9.4f  error=%+9.5f m  F^=%+8.2f N  misses=%llu  "
                    "recorded=%llu lost=%llu", r.time_s, tribo::scheme_name(r.scheme), r.c_hat, r.error_m,
                    r.friction_estimate_n, static_cast<unsigned long long>(r.plant_commands_missed), rows,
                    static_cast<unsigned long long>(lost));
    } else {
      std::snprintf(text, sizeof text, "%sm%u t=%.1f s recorded=%llu lost=%llu", line.empty() ? "" : " | ",
                    record->machine(), r.time_s, rows, static_cast<unsigned long long>(lost));
    }
    line += text;
  }
  return line;
}

// The reports of the machines recorded (summary.json, plots), side by side: each its own gnuplot runs.
void write_reports(const std::vector<const MachineRecord*>& records, bool name_machines) {
  std::vector<nlohmann::json> summaries(records.size());
  std::vector<std::exception_ptr> failed(records.size());
  std::vector<std::thread> threads;
  for (std::size_t i = 0; i < records.size(); ++i) {
    threads.emplace_back([&, i] {
      try {
        summaries[i] = monitor::write_report(records[i]->dir().string());
      } catch (...) {
        failed[i] = std::current_exception();
      }
    });
  }
  for (auto& t : threads) t.join();
  for (std::size_t i = 0; i < records.size(); ++i) {
    if (failed[i]) std::rethrow_exception(failed[i]);
    const nlohmann::json& summary = summaries[i];
    if (name_machines) std::printf("machine %u:\n", records[i]->machine());
    std::printf("%s", monitor::summary_table(summary).c_str());
    std::printf("record: %llu samples, %llu lost; report: %s/summary.json\n",
                static_cast<unsigned long long>(summary["record"]["samples_recorded"].get<std::uint64_t>()),
                static_cast<unsigned long long>(summary["record"]["samples_lost"].get<std::uint64_t>()),
                records[i]->dir().c_str());
  }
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
  int machines = 1;
  app.add_option("--machines", machines,
                 "record N machines (run.machine, +1, ...), each into machine-M/ of the run directory, with one "
                 "reader per topic: each status record reaches this host's monitor once (tribo up --machines)")
      ->check(CLI::Range(1, 64));
  return process.run(argc, argv, [&](const Params& params) {
    if (!runs_dir.empty()) out_dir = new_run_dir(runs_dir);
    if (out_dir.empty()) out_dir = params.run.out_dir;
    std::filesystem::create_directories(out_dir);
    const RtRequest rt = tribo::apps::monitor_realtime(params.rt);
    tribo::dds::log_realtime_outcome(apply_realtime(rt), rt);
    const std::filesystem::path out_path(out_dir);
    const auto first = static_cast<std::uint32_t>(params.run.machine);
    const auto n = static_cast<std::uint32_t>(machines);
    // One machine: its topics' names, in the run directory. Several: machine-M/ and "machine-M/" channels each.
    auto name_of = [&](std::uint32_t m) { return n == 1 ? std::string() : "machine-" + std::to_string(m); };
    auto prefix_of = [&](std::uint32_t m) { return n == 1 ? std::string() : name_of(m) + "/"; };
    // The live view (Foxglove WebSocket): a port taken does not stop the recording.
    // With DDS-Security the live view, which has none, serves this host only: it must not hand the network what
    // the domain protects.
    std::optional<LiveServer> live;
    const bool secure = tribo::dds::security_for(common, "monitor").enabled();
    if (params.run.live.foxglove_port > 0) {
      std::vector<LiveChannel> channels;
      for (std::uint32_t m = first; m < first + n; ++m) {
        const std::string p = prefix_of(m);
        namespace t = tribo::dds;
        channels.insert(channels.end(), {live_channel<msg::ControllerStatusBatch>(p, t::kControllerStatusTopic),
                                         live_channel<msg::MachineState>(p, t::kMachineStateTopic),
                                         live_channel<msg::MachineCommand>(p, t::kMachineCommandTopic),
                                         live_channel<msg::FrictionProfile>(p, t::kFrictionProfileTopic),
                                         live_channel<msg::ControllerConfig>(p, t::kControllerConfigTopic)});
      }
      try {
        live.emplace(params.run.live.foxglove_port, secure, std::move(channels), kTriboIdl);
        spdlog::info("live view: open ws://{}:{} in Foxglove (Open connection, Foxglove WebSocket){}",
                     secure ? std::string("127.0.0.1") : host_name(),
                     params.run.live.foxglove_port,
                     raw_topics ? "" : "; the plant's state and the commands only with --raw-topics");
      } catch (const std::exception& e) {
        spdlog::warn("{}: recording without it", e.what());
      }
    }
    // Each machine's record (record.csv, record.mcap and the rest); whatever happens below, the rows received so
    // far reach the files (~MachineRecord).
    std::vector<std::unique_ptr<MachineRecord>> records;
    std::map<std::uint32_t, Recorder*> recorders;
    std::map<std::uint32_t, LatchedState*> latched;
    std::map<std::uint32_t, TopicLog<msg::MachineState>*> state_logs;
    std::map<std::uint32_t, TopicLog<msg::MachineCommand>*> command_logs;
    for (std::uint32_t m = first; m < first + n; ++m) {
      Params mine = params;
      mine.run.machine = static_cast<int>(m);
      const auto& r = records.emplace_back(std::make_unique<MachineRecord>(
          mine, n == 1 ? out_path : out_path / name_of(m), live ? &*live : nullptr, prefix_of(m), raw_topics));
      recorders[m] = &r->recorder();
      latched[m] = &r->latched();
      if (raw_topics) {
        state_logs[m] = r->state_log();
        command_logs[m] = r->command_log();
      }
    }
    MachineDemux<msg::ControllerStatusBatch, Recorder> status_demux("controller status", recorders);
    MachineDemux<msg::FrictionProfile, LatchedState> profile_demux("a friction profile", latched);
    MachineDemux<msg::ControllerConfig, LatchedState> config_demux("a controller configuration", latched);
    MachineDemux<msg::MachineState, TopicLog<msg::MachineState>> state_demux(tribo::dds::kMachineStateTopic,
                                                                             state_logs);
    MachineDemux<msg::MachineCommand, TopicLog<msg::MachineCommand>> command_demux(tribo::dds::kMachineCommandTopic,
                                                                                   command_logs);
    {
      tribo::dds::Participant participant(params.run.domain_id, params.run.network,
                                          common.qos_file.empty() ? tribo::dds::default_qos_file() : common.qos_file,
                                          "tribo-monitor", tribo::dds::security_for(common, "monitor"));
      // One machine: readers of its samples only. Several: one reader per topic for all of them.
      auto reader = [&](const char* topic, const char* profile, fdds::DataReaderListener* listener) {
        return n == 1 ? participant.reader(first, topic, profile, listener)
                      : participant.reader_of_machines(n, topic, profile, listener);
      };
      reader(tribo::dds::kFrictionProfileTopic, tribo::dds::kLatchedReaderProfile, &profile_demux);
      reader(tribo::dds::kControllerConfigTopic, tribo::dds::kLatchedReaderProfile, &config_demux);
      fdds::DataReader* status_reader =
          reader(tribo::dds::kControllerStatusTopic, tribo::dds::kRecordReaderProfile, &status_demux);
      if (raw_topics) {
        reader(tribo::dds::kMachineStateTopic, tribo::dds::kCyclicReaderProfile, &state_demux);
        reader(tribo::dds::kMachineCommandTopic, tribo::dds::kCommandReaderProfile, &command_demux);
      }
      if (n == 1) {
        spdlog::info("recording machine {} into {}", first, out_dir);
      } else {
        spdlog::info("recording machines {} to {} into {}/machine-M", first, first + n - 1, out_dir);
      }

      // Under systemd: ready once a controller's status matched for each machine; fed while this loop runs.
      CycleLiveness loop;
      const tribo::dds::ServiceNotifier service(
          loop,
          [status_reader, n] {
            fdds::SubscriptionMatchedStatus s;
            return status_reader->get_subscription_matched_status(s) == ReturnCode_t::RETCODE_OK &&
                   s.current_count >= static_cast<std::int32_t>(n);
          },
          n == 1 ? "waiting for a controller's status" : "waiting for a controller's status of each machine",
          "recording into " + out_dir);
      const bool tty = isatty(STDERR_FILENO) != 0;
      const std::int64_t start_ns = tribo::now_ns();
      std::int64_t next_line_ns = start_ns;
      while (!stop_requested() && (duration_s <= 0.0 || tribo::now_ns() - start_ns < duration_s * 1e9)) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
        loop.beat();
        if (raw_topics) {
          for (const auto& r : records) r->flush_raw();
        }
        if (tribo::now_ns() < next_line_ns) continue;
        next_line_ns += tty ? 250'000'000 : 2'000'000'000;
        const std::string line = status_line(records);
        if (!line.empty()) std::fprintf(stderr, "%s%s%s", tty ? "\r" : "", line.c_str(), tty ? "" : "\n");
      }
      if (tty) std::fprintf(stderr, "\n");
      // Participant goes out of scope here: no more samples after this point.
    }
    nlohmann::json live_view;
    if (live) {
      const LiveServer::Counts c = live->counts();
      spdlog::info("live view: {} clients, {} frames sent, {} dropped (clients reading too slowly), {} bad requests",
                   c.clients, c.frames_sent, c.frames_dropped, c.bad_requests);
      live_view = {{"clients", c.clients}, {"frames_sent", c.frames_sent}, {"frames_dropped", c.frames_dropped},
                   {"bad_requests", c.bad_requests}};
    }
    std::vector<const MachineRecord*> recorded;
    for (const auto& r : records) {
      if (r->close(live_view) > 0) {
        recorded.push_back(r.get());
      } else {
        spdlog::warn("nothing was recorded of machine {}: is its controller running on domain {}?", r->machine(),
                     params.run.domain_id);
      }
    }
    if (!no_report) write_reports(recorded, n > 1);
    return recorded.size() == records.size() ? 0 : 2;
  });
}
