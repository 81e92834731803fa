#pragma once
// One machine's record in tribo-monitor: its directory's record.csv and record.mcap (with --raw-topics also
// plant_state.csv and command.csv), the sinks the readers' MachineDemux fill them through, the thread that writes
// record.csv, and at the end its run.json and report. A monitor of one machine records into its run directory; a
// monitor of several keeps one of these per machine, each in its machine-M/ (the layout of `tribo up --machines`).
#include <filesystem>
#include <optional>
#include <string>
#include <thread>

#include "listeners.hpp"
#include "tribo/params/params.hpp"

namespace tribo::monitor_node {

class MachineRecord {
 public:
  // Setup: creates dir and its files. live: the live view (nullptr: none), whose channels for this machine are
  // named live_prefix + topic. Throws std::runtime_error when a file cannot be made.
  MachineRecord(const Params& params, const std::filesystem::path& dir, LiveServer* live, std::string live_prefix,
                bool raw_topics)
      : machine_(static_cast<std::uint32_t>(params.run.machine)),
        dir_(dir),
        mcap_((prepare(dir, params) / "record.mcap").string(), live, std::move(live_prefix)),
        recorder_((dir / "record.csv").string(), &mcap_),
        latched_(&mcap_) {
    if (raw_topics) {
      state_log_.emplace((dir / "plant_state.csv").string(), tribo::dds::kMachineStateTopic, kMachineStateHeader,
                         format_state, &mcap_, state_time);
      command_log_.emplace((dir / "command.csv").string(), tribo::dds::kMachineCommandTopic, kCommandHeader,
                           format_command, &mcap_, command_time);
    }
    writer_ = std::thread([this] { recorder_.write_loop(); });
  }
  // Whatever happened, the rows received so far reach the file.
  ~MachineRecord() { finish(); }
  MachineRecord(const MachineRecord&) = delete;
  MachineRecord& operator=(const MachineRecord&) = delete;

  std::uint32_t machine() const { return machine_; }
  const std::filesystem::path& dir() const { return dir_; }
  Recorder& recorder() { return recorder_; }
  LatchedState& latched() { return latched_; }
  TopicLog<msg::MachineState>* state_log() { return state_log_ ? &*state_log_ : nullptr; }
  TopicLog<msg::MachineCommand>* command_log() { return command_log_ ? &*command_log_ : nullptr; }

  void flush_raw() {
    if (state_log_) state_log_->flush();
    if (command_log_) command_log_->flush();
  }

  // Once no reader hands it samples any more: record.csv written to the end, record.mcap closed, run.json written
  // (live_view: the live server's counts, or null). Returns the rows recorded. Throws std::runtime_error.
  std::uint64_t close(const nlohmann::json& live_view) {
    finish();
    mcap_.close();
    spdlog::info("recorded {} samples into {}", mcap_.messages(), (dir_ / "record.mcap").string());
    monitor::RunInfo info = latched_.info();
    info.kind = "live";
    info.live_view = live_view;
    if (state_log_) {
      flush_raw();
      info.streams = {{"machine_state", state_log_->counts()}, {"machine_command", command_log_->counts()}};
    }
    monitor::write_run_info(dir_.string(), info);
    spdlog::info("recorded {} cycles into {}", recorder_.rows(), (dir_ / "record.csv").string());
    return recorder_.rows();
  }

 private:
  static const std::filesystem::path& prepare(const std::filesystem::path& dir, const Params& params) {
    std::filesystem::create_directories(dir);
    std::ofstream(dir / "params.yaml") << params_to_yaml(params);
    return dir;
  }
  void finish() {
    recorder_.finish();
    if (writer_.joinable()) writer_.join();
  }

  std::uint32_t machine_;
  std::filesystem::path dir_;
  McapRecorder mcap_;
  Recorder recorder_;
  LatchedState latched_;
  std::optional<TopicLog<msg::MachineState>> state_log_;
  std::optional<TopicLog<msg::MachineCommand>> command_log_;
  std::thread writer_;
};

}  // namespace tribo::monitor_node
