#pragma once
// tribo-monitor's listeners: each reader's MachineDemux hands its samples to the machine's Recorder (every
// ControllerStatusBatch into record.csv, loss-free), raw topic logs (--raw-topics) and latched profiles and
// configuration; and the run directory. machine_record.hpp holds one machine's; monitor_main.cpp runs them.
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <condition_variable>
#include <ctime>
#include <deque>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <thread>

#include "tribo/common/liveness.hpp"
#include "tribo/common/signals.hpp"
#include "tribo/common/time.hpp"
#include "tribo/common/vocabulary.hpp"
#include "tribo/dds/node.hpp"
#include "tribo/dds/participant.hpp"
#include "tribo/dds/service.hpp"
#include "tribo/dds/status.hpp"
#include "tribo/dds/topics.hpp"
#include "tribo/monitor/report.hpp"

#include "mcap_recorder.hpp"

namespace tribo::monitor_node {
namespace fdds = eprosima::fastdds::dds;
using namespace tribo;

// One record row: one axis of one tick.
inline monitor::RecordRow to_row(const msg::ControllerTick& t, const msg::AxisStatus& s) {
  monitor::RecordRow r;
  static_cast<TickRow&>(r) = tribo::dds::from_msg(t);
  static_cast<AxisRow&>(r) = tribo::dds::from_msg(s);
  return r;
}

// Takes every sample of one reader and hands each to the sink of its machine (a Recorder, a TopicLog, a
// LatchedState): a monitor records the machines it was given (run.machine, and --machines), each into its own
// record. A sample of another machine is dropped, and its machine logged the first time.
template <class T, class Sink>
class MachineDemux : public fdds::DataReaderListener {
 public:
  // what: the samples, for the log ("controller status"). sinks: by machine.
  MachineDemux(const char* what, std::map<std::uint32_t, Sink*> sinks) : what_(what), sinks_(std::move(sinks)) {}

  void on_data_available(fdds::DataReader* reader) override {
    std::lock_guard<std::mutex> lock(mutex_);
    fdds::SampleInfo info;
    while (reader->take_next_sample(&sample_, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      const auto it = sinks_.find(sample_.machine());
      if (it != sinks_.end()) {
        it->second->take(sample_, info);
      } else if (others_.insert(sample_.machine()).second) {
        spdlog::info("{} of machine {} not recorded: this monitor records machine{} {} (run.machine, --machines)",
                     what_, sample_.machine(), sinks_.size() == 1 ? "" : "s", machines());
      }
    }
  }

 private:
  std::string machines() const {
    std::string list;
    for (const auto& [m, sink] : sinks_) list += (list.empty() ? "" : ", ") + std::to_string(m);
    return list;
  }

  const char* what_;
  std::map<std::uint32_t, Sink*> sinks_;
  std::mutex mutex_;
  T sample_;
  std::set<std::uint32_t> others_;
};

// Status samples arrive in a Fast DDS thread; a writer thread turns them into CSV rows and flushes every 10 ms.
class Recorder {
 public:
  // mcap: where every batch recorded also goes, as received (nullptr: nowhere).
  Recorder(const std::string& path, McapRecorder* mcap) : writer_(path), mcap_(mcap) {}

  // One batch of this recorder's machine (MachineDemux), from a Fast DDS thread.
  void take(const msg::ControllerStatusBatch& batch, const fdds::SampleInfo&) {
    std::lock_guard<std::mutex> lock(mutex_);
    std::size_t rows = 0;
    for (const auto& t : batch.ticks()) rows += t.axis_count();
    if (rows != batch.axes().size()) {  // its ticks do not own its rows: nothing of it can be trusted
      spdlog::error("a status batch of machine {} refused ({} so far): its {} ticks name {} axis rows, it carries {}",
                    batch.machine(), ++refused_batches_, batch.ticks().size(), rows, batch.axes().size());
      return;
    }
    std::size_t row = 0;
    for (const auto& t : batch.ticks()) {
      for (std::uint32_t i = 0; i < t.axis_count(); ++i) pending_.push_back(to_row(t, batch.axes()[row++]));
    }
    if (mcap_ != nullptr && !batch.ticks().empty()) {
      const msg::ControllerTick& first = batch.ticks().front();
      mcap_->record(tribo::dds::kControllerStatusTopic, batch, first.seq(), first.state_sample_time_ns());
    }
    cv_.notify_one();
  }

  void write_loop() {
    std::deque<monitor::RecordRow> batch;
    while (true) {
      {
        std::unique_lock<std::mutex> lock(mutex_);
        cv_.wait_for(lock, std::chrono::milliseconds(10), [&] { return !pending_.empty() || done_; });
        batch.swap(pending_);
        if (batch.empty() && done_) break;
      }
      for (auto& r : batch) {
        if (!have_t0_) {
          t0_ns_ = r.state_sample_time_ns;
          have_t0_ = true;
        }
        r.time_s = ns_to_s(r.state_sample_time_ns - t0_ns_);
        if (have_last_ && r.controller_id == last_.controller_id && r.seq > last_.seq + 1) {
          lost_ += r.seq - last_.seq - 1;
        }
        last_ = r;
        have_last_ = true;
        writer_.write(r);
      }
      rows_.store(writer_.rows(), std::memory_order_relaxed);
      batch.clear();
      writer_.flush();
    }
    writer_.flush();
  }

  void finish() {
    std::lock_guard<std::mutex> lock(mutex_);
    done_ = true;
    cv_.notify_one();
  }

  // For the live line (read from the main thread under the lock).
  bool last(monitor::RecordRow& out, std::uint64_t& lost) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!have_last_) return false;
    out = last_;
    lost = lost_;
    return true;
  }
  std::uint64_t rows() const { return rows_.load(std::memory_order_relaxed); }

 private:
  monitor::RecordWriter writer_;
  McapRecorder* mcap_;
  std::uint64_t refused_batches_ = 0;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<monitor::RecordRow> pending_;
  bool done_ = false;
  bool have_t0_ = false;
  std::int64_t t0_ns_ = 0;
  bool have_last_ = false;
  monitor::RecordRow last_;
  std::uint64_t lost_ = 0;
  std::atomic<std::uint64_t> rows_{0};
};

// A raw log of one best-effort topic (MachineState, MachineCommand) as CSV, one line per axis of each sample.
// These topics are best effort by
// design, so the log counts the samples it missed from the sequence numbers instead of promising none; the
// loss-free record of the loop is record.csv (every controller cycle, over the reliable status topic).
template <typename T>
class TopicLog {
 public:
  using Format = int (*)(const T&, std::size_t axis, char*, std::size_t);
  using Time = std::int64_t (*)(const T&);  // the sample's own time, ns (its log time in record.mcap)
  // topic: a constant of dds/topics.hpp, the channel in record.mcap.
  TopicLog(const std::string& path, const char* topic, const char* header, Format format, McapRecorder* mcap,
           Time time)
      : file_(std::fopen(path.c_str(), "w")), topic_(topic), format_(format), mcap_(mcap), time_(time) {
    if (file_ == nullptr) throw std::runtime_error("cannot create '" + path + "'");
    std::fprintf(file_, "%s\n", header);
  }
  ~TopicLog() { std::fclose(file_); }
  TopicLog(const TopicLog&) = delete;
  TopicLog& operator=(const TopicLog&) = delete;

  // One sample of this log's machine (MachineDemux), from a Fast DDS thread.
  void take(const T& sample, const fdds::SampleInfo& info) {
    std::lock_guard<std::mutex> lock(mutex_);
    char line[512];
    const std::uint64_t seq = sample.seq();
    // A new writer (restarted process) starts its own sequence: only a forward jump is a loss.
    if (have_last_ && info.publication_handle == last_writer_ && seq > last_seq_ + 1) lost_ += seq - last_seq_ - 1;
    have_last_ = true;
    last_seq_ = seq;
    last_writer_ = info.publication_handle;
    for (std::size_t a = 0; a < sample.axes().size(); ++a) {
      const int n = format_(sample, a, line, sizeof line);
      if (n > 0) std::fwrite(line, 1, static_cast<std::size_t>(std::min<int>(n, sizeof line - 1)), file_);
    }
    if (mcap_ != nullptr) mcap_->record(topic_, sample, seq, time_(sample));
    ++recorded_;
  }
  void flush() {
    std::lock_guard<std::mutex> lock(mutex_);
    std::fflush(file_);
  }
  nlohmann::json counts() {
    std::lock_guard<std::mutex> lock(mutex_);
    return {{"recorded", recorded_}, {"lost", lost_}};
  }

 private:
  std::FILE* file_;
  const char* topic_;
  Format format_;
  McapRecorder* mcap_;
  Time time_;
  std::mutex mutex_;
  bool have_last_ = false;
  std::uint64_t last_seq_ = 0;
  fdds::InstanceHandle_t last_writer_;
  std::uint64_t recorded_ = 0, lost_ = 0;
};

constexpr const char* kMachineStateHeader =
    "seq,sample_time_ns,position_m,velocity_mps,applied_force_n,true_friction_n,fault_flags,answered_seq,"
    "command_latency_ns,commands_missed,commands_rejected,command_source,axis,machine";
inline std::int64_t state_time(const msg::MachineState& m) { return m.sample_time_ns(); }
inline int format_state(const msg::MachineState& m, std::size_t axis, char* out, std::size_t size) {
  const msg::AxisState& s = m.axes()[axis];
  return std::snprintf(out, size, "%llu,%lld,%.12g,%.12g,%.9g,%.9g,%u,%llu,%lld,%llu,%llu,%llu,%zu,%u\n",
                       static_cast<unsigned long long>(m.seq()), static_cast<long long>(m.sample_time_ns()),
                       s.position_m(), s.velocity_mps(), s.applied_force_n(), s.true_friction_n(), s.fault_flags(),
                       static_cast<unsigned long long>(s.answered_seq()), static_cast<long long>(s.command_latency_ns()),
                       static_cast<unsigned long long>(s.commands_missed()),
                       static_cast<unsigned long long>(s.commands_rejected()),
                       static_cast<unsigned long long>(s.command_source()), axis, m.machine());
}

constexpr const char* kCommandHeader = "seq,answers_seq,state_sample_time_ns,force_n,enable,axis,machine";
inline std::int64_t command_time(const msg::MachineCommand& c) { return c.state_sample_time_ns(); }
inline int format_command(const msg::MachineCommand& c, std::size_t axis, char* out, std::size_t size) {
  const msg::AxisCommand& a = c.axes()[axis];
  return std::snprintf(out, size, "%llu,%llu,%lld,%.9g,%d,%zu,%u\n", static_cast<unsigned long long>(c.seq()),
                       static_cast<unsigned long long>(c.answers_seq()),
                       static_cast<long long>(c.state_sample_time_ns()), a.force_n(), a.enable() ? 1 : 0, axis,
                       c.machine());
}

// Latched topics: the profiles and the controller's configuration of one machine, kept as they arrive.
class LatchedState {
 public:
  // mcap: where every profile and configuration also goes, stamped with its arrival (nullptr: nowhere).
  explicit LatchedState(McapRecorder* mcap) : mcap_(mcap) {}

  // One profile, or one configuration, of this machine (MachineDemux), from a Fast DDS thread.
  void take(const msg::FrictionProfile& p, const fdds::SampleInfo&) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (mcap_ != nullptr) mcap_->record(tribo::dds::kFrictionProfileTopic, p, 0, now_ns());
    if (p.axis() != 0) return;  // the report draws axis 0
    try {
      const ProfileSet set = tribo::dds::from_msg(p);
      if (p.role() == msg::PROFILE_TRUE) {
        info_.true_profile = set;
        info_.has_true_profile = true;
        info_.c_true = p.scale_c();
      } else if (p.role() == msg::PROFILE_MODEL) {
        info_.model_profile = set;
        info_.has_model_profile = true;
      }
    } catch (const std::exception& e) {
      spdlog::warn("ignored a friction profile message: {}", e.what());
    }
  }
  void take(const msg::ControllerConfig& c, const fdds::SampleInfo&) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (mcap_ != nullptr) mcap_->record(tribo::dds::kControllerConfigTopic, c, c.revision(), now_ns());
    // Logged once per revision (the controller republishes it when its reference restarts, too).
    auto [it, fresh] = shown_revision_.try_emplace(c.axis(), c.revision());
    if (!fresh && it->second == c.revision()) return;
    it->second = c.revision();
    spdlog::info("controller configuration (machine {}, axis {}, revision {}): scheme {}, Kp {} N/m, Kd {} N s/m, "
                 "k {}, mu {}, limit {} N", c.machine(), c.axis(), c.revision(),
                 tribo::scheme_name(tribo::dds::from_msg(c.scheme())), c.kp_n_per_m(), c.kd_n_s_per_m(),
                 c.observer_k(), c.observer_mu(), c.force_limit_n());
  }
  monitor::RunInfo info() {
    std::lock_guard<std::mutex> lock(mutex_);
    return info_;
  }

 private:
  McapRecorder* mcap_;
  std::map<std::uint32_t, std::uint64_t> shown_revision_;  // configuration revision logged, per axis
  std::mutex mutex_;
  monitor::RunInfo info_;
};

// Setup. A new directory under `runs` named by the UTC time (a suffix if that second is taken), and runs/latest
// pointing at it (replaced atomically).
inline std::string new_run_dir(const std::filesystem::path& runs) {
  namespace fs = std::filesystem;
  fs::create_directories(runs);
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y%m%dT%H%M%SZ", &tm);
  std::string name = stamp;
  for (int n = 1; !fs::create_directory(runs / name); ++n) name = std::string(stamp) + "-" + std::to_string(n);
  const fs::path link = runs / "latest", tmp = runs / ".latest.new";
  fs::remove(tmp);
  fs::create_directory_symlink(name, tmp);
  fs::rename(tmp, link);
  return (runs / name).string();
}

}  // namespace tribo::monitor_node
