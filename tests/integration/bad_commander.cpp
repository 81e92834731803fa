// tribo-test-commander: a misbehaving controller for the plant-protection tests. It answers every MachineState
// with a good command (1 N, enabled, on every axis) for --good seconds, then with the bad kind chosen by --mode:
//   nan      force = NaN
//   inf      force = +Inf
//   huge     force = 1e9 N (beyond any plant.force_limit_n)
//   regress  the sequence number goes back by 10
//   other-machine  the command names machine 7, not the state's
//   axis-count     the command carries one axis more than the state
//   blind    (an intruder) 300 N every millisecond from the start, whether or not it sees any plant state
//   stranger (issue 14's runaway) answers every MachineState from the start, in sequence and with the right
//            answers_seq, with --force N (default +100 N) enabled: with --strength above the controller's the plant
//            applies it
// and logs axis 0 of every MachineState it receives to --out (CSV: seq, sample_time_ns, applied_force_n,
// fault_flags, answered_seq, arrival_ns, commands_refused), so the test can see what the plant did. Test code only: never installed.
#include <CLI/CLI.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <string>
#include <thread>

#include "tribo/common/rt.hpp"
#include "tribo/dds/participant.hpp"
#include "tribo/dds/topics.hpp"

namespace {
namespace fdds = eprosima::fastdds::dds;

class Commander : public fdds::DataReaderListener {
 public:
  Commander(fdds::DataWriter* writer, std::string mode, double good_s, double force_n, std::FILE* out)
      : writer_(writer), mode_(std::move(mode)), good_ns_(static_cast<std::int64_t>(good_s * 1e9)),
        stranger_force_n_(force_n), out_(out) {
    state_.axes().reserve(TRIBO_MAX_AXES);
    command_.axes().reserve(TRIBO_MAX_AXES + 1);
  }

  void on_data_available(fdds::DataReader* reader) override {
    while (reader->take_next_sample(&state_, &info_) == ReturnCode_t::RETCODE_OK) {
      if (!info_.valid_data || state_.axes().empty()) continue;
      const std::int64_t now = tribo::now_ns();
      const tribo::msg::AxisState& axis = state_.axes()[0];
      std::fprintf(out_, "%llu,%lld,%.9g,%u,%llu,%lld,%llu\n", static_cast<unsigned long long>(state_.seq()),
                   static_cast<long long>(state_.sample_time_ns()), axis.applied_force_n(), axis.fault_flags(),
                   static_cast<unsigned long long>(axis.answered_seq()), static_cast<long long>(now),
                   static_cast<unsigned long long>(state_.commands_refused()));
      if (start_ns_ == 0) start_ns_ = now;
      const bool bad = now - start_ns_ > good_ns_;
      if (bad && bad_since_ == 0) {
        bad_since_ = state_.sample_time_ns();
        std::fprintf(stderr, "[commander] bad commands (%s) from the answer to state %llu, sampled at %lld ns\n",
                     mode_.c_str(), static_cast<unsigned long long>(state_.seq()),
                     static_cast<long long>(bad_since_));
      }
      seq_ = (bad && mode_ == "regress") ? seq_ - 10 : seq_ + 1;
      command_.machine(bad && mode_ == "other-machine" ? 7 : state_.machine());
      command_.axes().resize(state_.axes().size() + (bad && mode_ == "axis-count" ? 1 : 0));
      command_.seq(seq_);
      command_.answers_seq(state_.seq());
      command_.state_sample_time_ns(state_.sample_time_ns());
      double force = mode_ == "stranger" ? stranger_force_n_ : 1.0;
      if (bad && mode_ == "nan") force = std::numeric_limits<double>::quiet_NaN();
      if (bad && mode_ == "inf") force = std::numeric_limits<double>::infinity();
      if (bad && mode_ == "huge") force = 1e9;
      for (auto& a : command_.axes()) {
        a.force_n(force);
        a.enable(true);
      }
      writer_->write(&command_);
    }
  }

 private:
  fdds::DataWriter* writer_;
  std::string mode_;
  std::int64_t good_ns_;
  double stranger_force_n_;
  std::FILE* out_;
  std::int64_t start_ns_ = 0;
  std::int64_t bad_since_ = 0;
  std::uint64_t seq_ = 1000;
  tribo::msg::MachineState state_;
  tribo::msg::MachineCommand command_;
  fdds::SampleInfo info_;
};
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tribo-test-commander: a misbehaving controller, for the plant-protection tests"};
  std::string mode, out, qos;
  int domain = 17;  // tribo's default (run.domain_id)
  int strength = -1;
  tribo::dds::Security security;
  double good_s = 1.0, duration_s = 4.0, force_n = 100.0;
  app.add_option("--mode", mode, "nan | inf | huge | regress | other-machine | axis-count | blind | stranger")
      ->required()
      ->check(CLI::IsMember({"nan", "inf", "huge", "regress", "other-machine", "axis-count", "blind", "stranger"}));
  app.add_option("--force", force_n, "stranger: the force it commands, N");
  app.add_option("--secure", security.dir, "DDS-Security key directory");
  app.add_option("--role", security.role, "DDS-Security role");
  app.add_option("--permissions-ca", security.permissions_ca, "check the documents against this CA instead");
  app.add_option("--strength", strength, "ownership strength of its commands (default: the QoS file's)");
  app.add_option("--good", good_s, "seconds of good commands first");
  app.add_option("--duration", duration_s, "seconds to run");
  app.add_option("--domain", domain, "DDS domain");
  app.add_option("--out", out, "CSV of the plant states received")->required();
  app.add_option("--qos", qos, "QoS file");
  CLI11_PARSE(app, argc, argv);
  std::FILE* file = std::fopen(out.c_str(), "w");
  if (!file) {
    std::fprintf(stderr, "cannot write %s\n", out.c_str());
    return 1;
  }
  std::fprintf(file, "seq,sample_time_ns,applied_force_n,fault_flags,answered_seq,arrival_ns,commands_refused\n");
  try {
    if (security.enabled() && security.role.empty()) security.role = "controller";
    // The listener outlives the participant: its reader may call it until the participant is gone.
    std::optional<Commander> commander;
    tribo::dds::Participant participant(domain, tribo::Network::subnet, qos.empty() ? tribo::dds::default_qos_file() : qos, "tribo-commander",
                                        security);
    // A misbehaving controller announces itself as machine 0's controller (so the plant checks its values); a
    // stranger and a blind intruder announce nothing (so the plant refuses them as strangers).
    const bool announce = mode != "stranger" && mode != "blind";
    fdds::DataWriter* writer = participant.writer(tribo::dds::kMachineCommandTopic, tribo::dds::kCommandWriterProfile,
                                                  nullptr, announce ? tribo::dds::controller_announcement(0) : "");
    if (strength >= 0) {
      fdds::DataWriterQos wq;
      writer->get_qos(wq);
      wq.ownership_strength().value = static_cast<std::uint32_t>(strength);
      writer->set_qos(wq);
    }
    if (mode == "blind") {
      // An intruder: it writes whether or not it can read the plant.
      tribo::msg::MachineCommand c;  // machine 0, one axis: tribo-plant-sim's defaults
      c.axes().resize(1);
      c.axes()[0].force_n(300.0);
      c.axes()[0].enable(true);
      const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(duration_s);
      for (std::uint64_t k = 1; std::chrono::steady_clock::now() < end; ++k) {
        c.seq(1000000 + k);
        c.answers_seq(k);
        writer->write(&c);
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
      std::fprintf(stderr, "[commander] blind: wrote for %.1f s\n", duration_s);
    } else {
      commander.emplace(writer, mode, good_s, force_n, file);
      participant.reader(tribo::dds::kMachineStateTopic, tribo::dds::kCyclicReaderProfile, &*commander);
      std::this_thread::sleep_for(std::chrono::duration<double>(duration_s));
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "[commander] %s\n", e.what());
    std::fclose(file);
    return 3;
  }
  std::fclose(file);
  return 0;
}
