// tribo-pingpong: the middleware floor for the latency bench. A bare Fast DDS ping-pong with tribo's own types,
// QoS file, participant profile, priority, period and core: the ping side publishes a MachineState of one axis on
// its own 1 kHz clock, the pong side answers each with a MachineCommand of one axis from its listener, and the ping side times
// the round trip (publish -> answer received), as the plant times tribo's sensor-to-actuator latency. No
// control math runs: what tribo adds on top of this is its own cost.
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <optional>
#include <thread>
#include <vector>

#include "tribo/common/rt.hpp"
#include "tribo/common/signals.hpp"
#include "tribo/common/spsc_queue.hpp"
#include "tribo/dds/node.hpp"
#include "tribo/dds/participant.hpp"
#include "tribo/dds/topics.hpp"

namespace {
namespace fdds = eprosima::fastdds::dds;
using namespace tribo;

// Pong: answers every state with a command, nothing else.
class Pong : public fdds::DataReaderListener {
 public:
  explicit Pong(fdds::DataWriter* writer) : writer_(writer) {
    state_.axes().reserve(TRIBO_MAX_AXES);
    command_.axes().resize(1);
  }
  void on_data_available(fdds::DataReader* reader) override {
    while (reader->take_next_sample(&state_, &info_) == ReturnCode_t::RETCODE_OK) {
      if (!info_.valid_data) continue;
      command_.seq(command_.seq() + 1);
      command_.answers_seq(state_.seq());
      command_.state_sample_time_ns(state_.sample_time_ns());
      writer_->write(&command_);
    }
  }

 private:
  fdds::DataWriter* writer_;
  msg::MachineState state_;
  msg::MachineCommand command_;
  fdds::SampleInfo info_;
};

// Ping's receive side: stamps each answer and hands (seq, arrival) to the clock thread.
struct Answer {
  std::uint64_t seq;
  std::int64_t arrival_ns;
};
class PingInbox : public fdds::DataReaderListener {
 public:
  PingInbox() { command_.axes().reserve(TRIBO_MAX_AXES); }
  void on_data_available(fdds::DataReader* reader) override {
    while (reader->take_next_sample(&command_, &info_) == ReturnCode_t::RETCODE_OK) {
      if (info_.valid_data) queue.push(Answer{command_.answers_seq(), tribo::now_ns()});
    }
  }
  SpscQueue<Answer, 1024> queue;

 private:
  msg::MachineCommand command_;
  fdds::SampleInfo info_;
};

}  // namespace

int main(int argc, char** argv) {
  tribo::install_stop_handlers();  // first: a stop during the set-up is kept (common/signals.hpp)
  CLI::App app{"tribo-pingpong: bare Fast DDS round trip with tribo's types and QoS (the bench's middleware floor)"};
  std::string role = "ping", out_file, qos_file;
  double duration_s = 10.0, period_s = 0.001;
  int priority = 80, cpu = 1, domain = 0;
  app.add_option("role", role, "ping or pong")->check(CLI::IsMember({"ping", "pong"}));
  app.add_option("--duration", duration_s, "ping: seconds to run");
  app.add_option("--period", period_s, "ping: period, s");
  app.add_option("--priority", priority, "SCHED_FIFO priority, 0 = none");
  app.add_option("--cpu", cpu, "CPU to pin to, -1 = any");
  app.add_option("--domain", domain, "DDS domain");
  app.add_option("--qos", qos_file, "QoS file (default: tribo's)");
  app.add_option("--out", out_file, "ping: write the round trips, us, one per line, here");
  CLI11_PARSE(app, argc, argv);
  tribo::dds::setup_logging(role);
  try {
    const RtRequest rt{priority, cpu, true};
    tribo::dds::log_realtime_outcome(apply_realtime(rt), rt);
    // The listeners outlive the participant: its readers may call them until the participant is gone.
    std::optional<Pong> pong;
    PingInbox inbox;
    tribo::dds::Participant participant(domain, tribo::Network::subnet, qos_file.empty() ? tribo::dds::default_qos_file() : qos_file,
                                        "tribo-pingpong-" + role);
    if (role == "pong") {
      pong.emplace(participant.writer(tribo::dds::kMachineCommandTopic, tribo::dds::kCommandWriterProfile));
      participant.reader(tribo::dds::kMachineStateTopic, tribo::dds::kCyclicReaderProfile, &*pong);
      while (!stop_requested()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
      return 0;
    }
    auto* writer = participant.writer(tribo::dds::kMachineStateTopic, tribo::dds::kCyclicWriterProfile);
    participant.reader(tribo::dds::kMachineCommandTopic, tribo::dds::kCommandReaderProfile, &inbox);
    msg::MachineState state;
    state.axes().resize(1);
    writer->register_instance(&state);
    // Wait for the pong to match (answers to a probe), up to 10 s.
    const std::int64_t period_ns = static_cast<std::int64_t>(std::llround(period_s * 1e9));
    std::array<std::int64_t, 256> sent{};
    std::vector<double> rtt_us;
    rtt_us.reserve(static_cast<std::size_t>(duration_s / period_s) + 16);
    std::uint64_t seq = 0, answered = 0;
    bool matched = false;
    std::int64_t tick = tribo::now_ns();
    const std::int64_t give_up = tick + 10'000'000'000LL;
    std::int64_t end = 0;
    while (!stop_requested()) {
      tick += period_ns;
      sleep_until_ns(tick);
      Answer a;
      while (inbox.queue.pop(a)) {
        if (!matched) {
          matched = true;
          end = tribo::now_ns() + static_cast<std::int64_t>(duration_s * 1e9);
          seq += 1000;  // start timing on a fresh sequence
          continue;
        }
        if (a.seq <= seq && a.seq + sent.size() > seq) {
          rtt_us.push_back(static_cast<double>(a.arrival_ns - sent[a.seq % sent.size()]) * 1e-3);
          ++answered;
        }
      }
      if (!matched && tick > give_up) {
        spdlog::error("no pong answered within 10 s on domain {}", domain);
        return 1;
      }
      if (matched && tick > end) break;
      state.seq(++seq);
      state.sample_time_ns(tick);
      const std::int64_t t = tribo::now_ns();
      sent[seq % sent.size()] = t;
      state.publish_time_ns(t);
      writer->write(&state);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (!out_file.empty()) {
      std::ofstream out(out_file);
      for (double v : rtt_us) out << v << "\n";
    }
    std::sort(rtt_us.begin(), rtt_us.end());
    auto pct = [&](double p) {
      if (rtt_us.empty()) return std::nan("");
      const auto rank = static_cast<std::size_t>(std::ceil(p / 100.0 * static_cast<double>(rtt_us.size())));
      return rtt_us[std::min(rtt_us.size() - 1, rank == 0 ? 0 : rank - 1)];
    };
    std::printf("{\"count\": %zu, \"p50\": %.3f, \"p99\": %.3f, \"p99_9\": %.3f, \"max\": %.3f}\n", rtt_us.size(),
                pct(50), pct(99), pct(99.9), rtt_us.empty() ? 0.0 : rtt_us.back());
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 0;
}
