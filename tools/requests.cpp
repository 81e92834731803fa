// The request clients of `tribo`: enable|disable (an OperatorRequest, answered by what the target publishes) and
// configure (a ControllerConfig request, answered by the new revision).
#include <chrono>
#include <cstdio>
#include <map>
#include <set>
#include <string>
#include <thread>

#include "tools/commands.hpp"
#include "tribo/params/params.hpp"
#include "tribo/common/rt.hpp"
#include "tribo/common/vocabulary.hpp"
#include "tribo/dds/node.hpp"
#include "tribo/dds/participant.hpp"
#include "tribo/dds/topics.hpp"

namespace tribo::commands {
namespace {
namespace fdds = eprosima::fastdds::dds;
using tribo::Params;
tribo::Params request_params(const std::vector<std::string>& sets) {
  tribo::Params params;
  for (const auto& s : sets) tribo::set_param(s, params);
  tribo::validate(params);
  return params;
}

// Waits until `matched()` (a count of matched endpoints, or -1 if it cannot be read) is non-zero and has not changed
// for settle_s; false if it stayed zero until timeout_s.
template <typename Count>
bool wait_settled(Count matched, double timeout_s, double settle_s) {
  const auto now = [] { return std::chrono::steady_clock::now(); };
  const auto deadline = now() + std::chrono::duration<double>(timeout_s);
  int count = 0;
  auto last_change = now();
  for (int n = matched(); n >= 0 && now() < deadline; n = matched()) {
    if (n != count) {
      count = n;
      last_change = now();
    }
    if (count > 0 && now() - last_change >= std::chrono::duration<double>(settle_s)) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return count > 0;
}

// Waits until `writer` has matched a reader, then until no other has matched for settle_s (the readers of the
// processes already running come in one burst of discovery, some ms apart, and a volatile request reaches only
// those matched when it is written); false if none matched within timeout_s.
bool wait_matched(fdds::DataWriter* writer, double timeout_s, double settle_s) {
  return wait_settled([writer] {
    fdds::PublicationMatchedStatus s;
    return writer->get_publication_matched_status(s) == ReturnCode_t::RETCODE_OK ? s.current_count : -1;
  }, timeout_s, settle_s);
}

// The same for a reader: every machine's writers on the domain are then known to it.
void wait_reader_settled(fdds::DataReader* reader, double timeout_s, double settle_s) {
  wait_settled([reader] {
    fdds::SubscriptionMatchedStatus s;
    return reader->get_subscription_matched_status(s) == ReturnCode_t::RETCODE_OK ? s.current_count : -1;
  }, timeout_s, settle_s);
}

// A controller's request is sent again for at least this long, even once answered: a hot standby publishes no
// status until it drives, so nothing says it got the request, and one that matched after the first write would
// otherwise never get it (the soak of 2026-12-22: a standby restarted before an enable stayed waiting, and did not
// cover the next kill -9 of the active, 3 times in 12). Enabling an enabled controller does nothing.
constexpr auto kControllerResend = std::chrono::milliseconds(1000);
// How long the matched request readers must stay the same before the first write.
constexpr double kMatchSettleS = 0.3;
// How long the matched answer writers must stay the same before the machines on the domain are counted: on a
// host busy with four machines (12 real-time processes) a tool's reader matched their writers over up to 1 s
// (measured 2026-12-23, either network); a machine not matched yet is not counted (the answer names the machines).
constexpr double kDiscoverySettleS = 0.5;
// Once the request readers are matched, every machine's status (about every 15 ms) or state (every period) is
// flowing: how long to read them after the first, to know the machines on the domain.
constexpr double kMachinesSettleS = 0.1;

const char* state_name(tribo::msg::ControllerState s) {
  switch (s) {
    case tribo::msg::CONTROLLER_ACTIVE: return "driving the plant";
    case tribo::msg::CONTROLLER_LATCHED: return "latched";
    case tribo::msg::CONTROLLER_STANDBY: return "standby";
    case tribo::msg::CONTROLLER_WAITING: break;
  }
  return "waiting for consistent plant samples";
}

// The machines a request addresses, of those seen on the domain; empty, with the reason in `problem`, when the
// choice addresses none.
std::set<std::uint32_t> addressed_machines(const MachineChoice& choice, const std::set<std::uint32_t>& seen,
                                           const char* what, int domain, std::string& problem) {
  auto list = [&seen] {
    std::string s;
    for (const std::uint32_t m : seen) s += (s.empty() ? "" : ", ") + std::to_string(m);
    return s;
  };
  if (choice.text == "all" || choice.text.empty()) {
    if (seen.empty()) {
      problem = std::string("no ") + what + " on DDS domain " + std::to_string(domain);
    } else if (seen.size() > 1 && choice.text.empty()) {
      problem = "machines " + list() + " on DDS domain " + std::to_string(domain) +
                ": which? Name one with --machine M, or every one with --machine all";
    } else {
      return seen;
    }
    return {};
  }
  char* end = nullptr;
  const unsigned long m = std::strtoul(choice.text.c_str(), &end, 10);
  if (end == choice.text.c_str() || *end != '\0' || choice.text[0] == '-' || m > 1'000'000) {
    problem = "--machine '" + choice.text + "': give a machine's id (its run.machine, 0 .. 1000000) or all";
    return {};
  }
  return {static_cast<std::uint32_t>(m)};
}

// Reads `take` (which adds the machines of what it read to `seen`) until one machine showed up and then for
// settle_s more, or until timeout_s.
template <typename Take>
void gather_machines(Take take, std::set<std::uint32_t>& seen, double timeout_s, double settle_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  std::chrono::steady_clock::time_point first{};
  while (std::chrono::steady_clock::now() < deadline) {
    take();
    if (!seen.empty() && first == std::chrono::steady_clock::time_point{}) first = std::chrono::steady_clock::now();
    if (!seen.empty() && std::chrono::steady_clock::now() - first >= std::chrono::duration<double>(settle_s)) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

bool named_one(const MachineChoice& choice) { return !choice.text.empty() && choice.text != "all"; }

// --machine, else the run.machine a --set gave (the machine's own parameters name it), else none.
MachineChoice machine_choice(const MachineChoice& given, const std::vector<std::string>& sets, const Params& params) {
  if (!given.text.empty()) return given;
  for (const auto& s : sets) {
    if (s.rfind("run.machine=", 0) == 0) return {std::to_string(params.run.machine)};
  }
  return given;
}

}  // namespace

// tribo enable|disable plant|controller: an OperatorRequest, delivered reliably, and the answer read back from
// what the target publishes: the plant's fault bits in its state (latched or not), the controller's state in its
// status (driving or latched). The command succeeds once every addressed axis shows the asked-for state, and says
// why not otherwise. The request is idempotent and sent again every 200 ms meanwhile: the writer may match one
// process's request reader before another's, and a volatile request reaches only the readers matched when it is
// sent.
int request(const RequestOptions& options) {
  RequestOptions o = options;
  const std::string& target = o.target;
  const bool enable = o.enable;
  const int axis = o.axis;
  const double timeout_s = o.timeout_s;
  const tribo::Params params = request_params(o.sets);
  o.machine = machine_choice(o.machine, o.sets, params);
  const bool to_plant = target == "plant";
  tribo::dds::Participant participant(params.run.domain_id, params.run.network, o.qos.empty() ? tribo::dds::default_qos_file() : o.qos,
                                      "tribo-request", tribo::dds::Security{o.secure_dir, "operator", ""});
  fdds::DataReader* answers =
      to_plant ? participant.reader(tribo::dds::kMachineStateTopic, tribo::dds::kCyclicReaderProfile)
               : participant.reader(tribo::dds::kControllerStatusTopic, tribo::dds::kSampledReaderProfile);
  fdds::DataWriter* writer = participant.writer(tribo::dds::kOperatorRequestTopic, tribo::dds::kRequestWriterProfile);
  if (!wait_matched(writer, 3.0, kMatchSettleS)) {
    std::fprintf(stderr, "tribo: nothing listens for requests on DDS domain %d: is the %s running?\n",
                 params.run.domain_id, target.c_str());
    return 1;
  }
  std::set<std::uint32_t> on_domain;
  if (!named_one(o.machine)) {
    wait_reader_settled(answers, timeout_s, kDiscoverySettleS);
    gather_machines(
        [&] {
          fdds::SampleInfo info;
          tribo::msg::MachineState st;
          tribo::msg::ControllerStatusBatch batch;
          while (to_plant ? answers->take_next_sample(&st, &info) == ReturnCode_t::RETCODE_OK
                          : answers->take_next_sample(&batch, &info) == ReturnCode_t::RETCODE_OK) {
            if (info.valid_data) on_domain.insert(to_plant ? st.machine() : batch.machine());
          }
        },
        on_domain, timeout_s, kMachinesSettleS);
  }
  std::string problem;
  const std::set<std::uint32_t> machines = addressed_machines(
      o.machine, on_domain, to_plant ? "plant state" : "controller status", params.run.domain_id, problem);
  if (machines.empty()) {
    std::fprintf(stderr, "tribo: %s\n", problem.c_str());
    return 1;
  }
  tribo::msg::OperatorRequest r;
  r.seq(static_cast<std::uint64_t>(std::chrono::system_clock::now().time_since_epoch().count()));
  r.target(to_plant ? tribo::msg::TARGET_PLANT : tribo::msg::TARGET_CONTROLLER);
  r.action(enable ? tribo::msg::ACTION_ENABLE : tribo::msg::ACTION_DISABLE);
  r.axis(axis);
  r.machine(o.machine.text == "all" ? -1 : static_cast<std::int32_t>(*machines.begin()));
  const std::int64_t sent_ns = tribo::now_ns();
  const auto first_sent = std::chrono::steady_clock::now();
  writer->write(&r);

  // Per addressed axis: whether it is in the asked-for state, and what to say about it.
  struct Seen {
    bool ok = false;
    std::string text;
  };
  std::map<std::pair<std::uint32_t, std::uint32_t>, Seen> seen;  // by machine and axis
  auto addressed = [&](std::uint32_t a) { return axis < 0 || a == static_cast<std::uint32_t>(axis); };
  auto read_answers = [&] {
    fdds::SampleInfo info;
    if (to_plant) {
      tribo::msg::MachineState st;
      while (answers->take_next_sample(&st, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data || machines.count(st.machine()) == 0 || st.sample_time_ns() <= sent_ns) continue;
        for (std::uint32_t a = 0; a < st.axes().size(); ++a) {
          if (!addressed(a)) continue;
          const bool latched = (st.axes()[a].fault_flags() & tribo::msg::PLANT_FAULT_LATCHED) != 0;
          seen[{st.machine(), a}] = {enable ? !latched : latched, latched ? "latched" : "accepting commands"};
        }
      }
      return;
    }
    tribo::msg::ControllerStatusBatch batch;
    while (answers->take_next_sample(&batch, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data || machines.count(batch.machine()) == 0) continue;
      std::size_t row = 0;
      for (const auto& t : batch.ticks()) {
        for (std::uint32_t i = 0; i < t.axis_count() && row < batch.axes().size(); ++i) {
          const auto& c = batch.axes()[row++];
          if (t.cycle_start_ns() <= sent_ns || !addressed(c.axis())) continue;
          const bool driving = c.state() == tribo::msg::CONTROLLER_ACTIVE || c.state() == tribo::msg::CONTROLLER_STANDBY;
          const bool ok_axis = enable ? driving : c.state() == tribo::msg::CONTROLLER_LATCHED;
          std::string text = state_name(c.state());
          if (enable && !ok_axis) {
            text += " (" + tribo::fault_names(c.faults()) + "; " + std::to_string(c.consistent_samples()) +
                    " consistent samples in a row, " + std::to_string(params.controller.supervisor.consistent_samples) +
                    " needed; an axis outside its envelope is not enabled: see the controller's log)";
          }
          seen[{batch.machine(), c.axis()}] = {ok_axis, text};
        }
      }
    }
  };
  auto done = [&] {
    std::set<std::uint32_t> answered;
    for (const auto& [key, v] : seen) answered.insert(key.first);
    if (seen.empty() || answered != machines) return false;
    for (const auto& [a, v] : seen) {
      if (!v.ok) return false;
    }
    return true;
  };
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  auto next_send = std::chrono::steady_clock::now() + std::chrono::milliseconds(200);
  auto resending = [&] { return !to_plant && std::chrono::steady_clock::now() - first_sent < kControllerResend; };
  while ((!done() || resending()) && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    read_answers();
    if (std::chrono::steady_clock::now() >= next_send && (!done() || resending())) {
      r.seq(r.seq() + 1);
      writer->write(&r);
      next_send += std::chrono::milliseconds(200);
    }
  }
  std::set<std::uint32_t> answered;
  for (const auto& [key, v] : seen) {
    answered.insert(key.first);
    std::fprintf(stderr, "tribo: %s of machine %u, axis %u: %s\n", target.c_str(), key.first, key.second,
                 v.text.c_str());
  }
  for (const std::uint32_t m : machines) {
    if (answered.count(m) != 0) continue;
    std::fprintf(stderr, "tribo: no %s of machine %u%s within %.0f s on DDS domain %d: is %s running?\n",
                 to_plant ? "plant state" : "controller cycle", m,
                 axis < 0 ? "" : (" with axis " + std::to_string(axis)).c_str(), timeout_s, params.run.domain_id,
                 to_plant ? "its plant" : "its plant (the controller cycles on its samples)");
  }
  return done() ? 0 : 1;
}

// tribo configure: changes scheme and gains of a running controller. Starts from the configuration the controller
// publishes (latched), applies the options given, sends the request and waits for the new revision.

int configure(const ConfigureOptions& options) {
  ConfigureOptions o = options;
  const tribo::Params params = request_params(o.sets);
  o.machine = machine_choice(o.machine, o.sets, params);
  if (!o.scheme.empty() && !tribo::scheme_from_name(o.scheme)) {
    std::fprintf(stderr, "tribo: scheme '%s' is not one of none|constant|position|asymmetric\n", o.scheme.c_str());
    return 1;
  }
  tribo::dds::Participant participant(params.run.domain_id, params.run.network, o.qos.empty() ? tribo::dds::default_qos_file() : o.qos,
                                      "tribo-configure", tribo::dds::Security{o.secure_dir, "operator", ""});
  fdds::DataReader* active = participant.reader(tribo::dds::kControllerConfigTopic, tribo::dds::kLatchedReaderProfile);
  fdds::DataWriter* writer = participant.writer(tribo::dds::kConfigRequestTopic, tribo::dds::kRequestWriterProfile);
  using Key = std::pair<std::uint32_t, std::uint32_t>;  // machine, axis
  std::map<Key, tribo::msg::ControllerConfig> current;
  std::set<std::uint32_t> machines;  // addressed (empty until chosen: every machine's configuration is read)
  auto read_configs = [&] {
    tribo::msg::ControllerConfig c;
    fdds::SampleInfo info;
    while (active->take_next_sample(&c, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data || (o.axis >= 0 && c.axis() != static_cast<std::uint32_t>(o.axis))) continue;
      if (machines.empty() || machines.count(c.machine()) != 0) current[{c.machine(), c.axis()}] = c;
    }
  };
  auto until = [&](double s, auto pred) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(s);
    while (!pred() && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      read_configs();
    }
    return pred();
  };
  // Latched samples arrive shortly after matching; give every axis (and every machine) a moment to show up: read
  // until no new one came for kMatchSettleS. A machine named waits for its own, however late its writer matches
  // (a busy host: asked for machine 2 of four, the tool had matched 0, 1 and 3, and said machine 2 had none).
  wait_reader_settled(active, o.timeout_s, kDiscoverySettleS);
  std::string ignored;
  const std::set<std::uint32_t> named =
      named_one(o.machine) ? addressed_machines(o.machine, {}, "", 0, ignored) : std::set<std::uint32_t>{};
  until(o.timeout_s, [&] {
    for (const auto& entry : current) {
      if (named.empty() || named.count(entry.first.first) != 0) return true;
    }
    return false;
  });
  for (std::size_t known = 0; known != current.size();) {
    known = current.size();
    until(kMatchSettleS, [] { return false; });
  }
  std::set<std::uint32_t> on_domain;
  for (const auto& [key, c] : current) on_domain.insert(key.first);
  std::string problem;
  machines = addressed_machines(o.machine, on_domain, "controller configuration", params.run.domain_id, problem);
  for (auto it = current.begin(); it != current.end();) {
    it = machines.count(it->first.first) != 0 ? std::next(it) : current.erase(it);
  }
  if (machines.empty() || current.empty()) {
    if (problem.empty()) {
      problem = "no controller configuration of machine " + o.machine.text +
                (o.axis < 0 ? "" : ", axis " + std::to_string(o.axis)) + " on DDS domain " +
                std::to_string(params.run.domain_id) + ": is its tribo-controller running?";
    }
    std::fprintf(stderr, "tribo: %s\n", problem.c_str());
    return 1;
  }
  if (!wait_matched(writer, 3.0, kMatchSettleS)) {
    std::fprintf(stderr, "tribo: the controller does not listen for configuration requests\n");
    return 1;
  }
  std::map<Key, std::uint64_t> before;
  for (auto [key, c] : current) {
    before[key] = c.revision();
    if (!o.scheme.empty()) c.scheme(tribo::dds::to_msg(*tribo::scheme_from_name(o.scheme)));
    if (o.kp) c.kp_n_per_m(*o.kp);
    if (o.kd) c.kd_n_s_per_m(*o.kd);
    if (o.k) c.observer_k(*o.k);
    if (o.mu) c.observer_mu(*o.mu);
    writer->write(&c);
  }
  writer->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(3, 0));
  const bool applied = until(o.timeout_s, [&] {
    for (const auto& [key, rev] : before) {
      if (current[key].revision() <= rev) return false;
    }
    return true;
  });
  for (const auto& [key, c] : current) {
    if (c.revision() > before[key]) {
      std::fprintf(stderr, "tribo: machine %u, axis %u: revision %llu in effect: scheme %s, Kp %g N/m, Kd %g N s/m, "
                   "k %g, mu %g\n", key.first, key.second, static_cast<unsigned long long>(c.revision()),
                   tribo::scheme_name(tribo::dds::from_msg(c.scheme())), c.kp_n_per_m(), c.kd_n_s_per_m(),
                   c.observer_k(), c.observer_mu());
    } else {
      std::fprintf(stderr, "tribo: machine %u, axis %u: not applied within %.0f s: the controller refused it (its log "
                   "says why) or runs no cycles (no plant)\n", key.first, key.second, o.timeout_s);
    }
  }
  return applied ? 0 : 1;
}

}  // namespace tribo::commands
