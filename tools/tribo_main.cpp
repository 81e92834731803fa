// tribo: the front door. `tribo up` starts the monitor, the controller and the plant emulator on this host with
// their real-time settings and stops them cleanly; `tribo report` rebuilds a run's report; `tribo params`
// prints every parameter with its default, unit and range; `tribo enable|disable plant|controller` and
// `tribo configure` act on running processes; `tribo bench` measures.
#include <CLI/CLI.hpp>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <iostream>
#include <string>
#include <thread>
#include <vector>

#include "tribo/common/params.hpp"
#include "tribo/common/signals.hpp"
#include "tools/bench.hpp"
#include "tools/calibrate.hpp"
#include "tribo/common/vocabulary.hpp"
#include "tribo/dds/node.hpp"
#include "tribo/dds/participant.hpp"
#include "tribo/dds/topics.hpp"
#include "tribo/monitor/report.hpp"

extern char** environ;

namespace {
namespace fs = std::filesystem;

fs::path bin_dir() { return fs::read_symlink("/proc/self/exe").parent_path(); }

// --secure of the subcommand in use (empty: no DDS-Security).
std::string g_secure_dir;

struct Child {
  std::string name;
  pid_t pid = -1;
  bool running = false;
  int status = 0;
};

Child spawn(const std::string& name, const std::vector<std::string>& args) {
  const std::string exe = (bin_dir() / name).string();
  if (!fs::exists(exe)) throw std::runtime_error(exe + " not found: build the project first (scripts/build)");
  std::vector<char*> argv;
  argv.push_back(const_cast<char*>(exe.c_str()));
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  Child c{name};
  if (posix_spawn(&c.pid, exe.c_str(), nullptr, nullptr, argv.data(), environ) != 0) {
    throw std::runtime_error("cannot start " + exe);
  }
  c.running = true;
  return c;
}

bool reap(Child& c, bool block) {
  if (!c.running) return true;
  const pid_t r = waitpid(c.pid, &c.status, block ? 0 : WNOHANG);
  if (r == c.pid) c.running = false;
  return !c.running;
}

void stop(Child& c, double timeout_s) {
  if (!c.running) return;
  kill(c.pid, SIGTERM);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (!reap(c, false) && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (c.running) {
    std::fprintf(stderr, "[tribo] %s did not stop within %.0f s: killing it\n", c.name.c_str(), timeout_s);
    kill(c.pid, SIGKILL);
    reap(c, true);
  }
}

bool ok(const Child& c) { return WIFEXITED(c.status) && WEXITSTATUS(c.status) == 0; }

int up(const std::vector<std::string>& configs, const std::vector<std::string>& sets, double duration_s, const std::string& out,
       bool monitor, bool raw_topics, const std::string& qos, bool standby, const std::string& plant) {
  tribo::Params params;
  for (const auto& file : configs) tribo::load_params_yaml(file, params);
  for (const auto& s : sets) tribo::set_param(s, params);
  tribo::validate(params);  // fail here, before anything starts, with the same message the processes would give
  std::vector<std::string> common;
  for (const auto& file : configs) common.insert(common.end(), {"--config", file});
  for (const auto& s : sets) common.insert(common.end(), {"--set", s});
  if (!qos.empty()) common.insert(common.end(), {"--qos", qos});
  if (!g_secure_dir.empty()) common.insert(common.end(), {"--secure", g_secure_dir});
  const std::string out_dir = out.empty() ? params.run.out_dir : out;
  if (duration_s < 0) duration_s = params.run.duration_s;

  tribo::install_stop_handlers();
  std::vector<Child> children;
  std::fprintf(stderr, "[tribo] starting: monitor on CPU %d, controller (FIFO %d) on CPU %d, plant (FIFO %d) on CPU %d; "
               "run directory %s\n",
               params.rt.monitor_cpu, params.rt.controller_priority, params.rt.controller_cpu,
               params.rt.plant_priority, params.rt.plant_cpu, out_dir.c_str());
  if (monitor) {
    auto args = common;
    args.insert(args.end(), {"--out", out_dir});
    if (raw_topics) args.push_back("--raw-topics");
    children.push_back(spawn("tribo-monitor", args));
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  children.push_back(spawn("tribo-controller", common));
  if (standby) {
    auto args = common;
    args.insert(args.end(), {"--set", "controller.role=standby"});
    children.push_back(spawn("tribo-controller", args));
  }
  // Let discovery match controller and monitor before the first state arrives, so the record starts at cycle 1.
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  if (plant == "sim") {
    children.push_back(spawn("tribo-plant-sim", common));
  } else {
    if (plant == "virtual-drive") {
      children.push_back(spawn("tribo-virtual-drive", common));
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    auto args = common;
    // Against tribo-virtual-drive the bridge also reads the simulated table's true friction, for the report.
    if (plant == "virtual-drive") args.insert(args.end(), {"--set", "drive.simulated_friction=on"});
    children.push_back(spawn("tribo-drive-bridge", args));
  }

  const auto start = std::chrono::steady_clock::now();
  bool failed = false;
  while (!tribo::stop_requested()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    for (auto& c : children) {
      if (reap(c, false)) {
        std::fprintf(stderr, "[tribo] %s exited unexpectedly (status %d): stopping the others\n", c.name.c_str(),
                     c.status);
        failed = true;
      }
    }
    if (failed) break;
    if (duration_s > 0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >= duration_s) {
      break;
    }
  }
  std::fprintf(stderr, "[tribo] stopping\n");
  // Plant first (the table stops being driven by a clock), then the controller, then the monitor, which
  // records to the end and writes the report.
  for (auto it = children.rbegin(); it != children.rend(); ++it) stop(*it, it->name == "tribo-monitor" ? 120.0 : 5.0);
  for (const auto& c : children) {
    if (!ok(c)) {
      std::fprintf(stderr, "[tribo] %s ended with status %d\n", c.name.c_str(), c.status);
      failed = true;
    }
  }
  return failed ? 1 : 0;
}

namespace fdds = eprosima::fastdds::dds;

tribo::Params request_params(const std::vector<std::string>& sets) {
  tribo::Params params;
  for (const auto& s : sets) tribo::set_param(s, params);
  tribo::validate(params);
  return params;
}

// Waits until `writer` has matched a reader; false after timeout_s.
bool wait_matched(fdds::DataWriter* writer, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  fdds::PublicationMatchedStatus matched;
  while (writer->get_publication_matched_status(matched) == ReturnCode_t::RETCODE_OK && matched.current_count == 0 &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return matched.current_count > 0;
}

const char* state_name(tribo::msg::ControllerState s) {
  switch (s) {
    case tribo::msg::CONTROLLER_ACTIVE: return "driving the plant";
    case tribo::msg::CONTROLLER_LATCHED: return "latched";
    case tribo::msg::CONTROLLER_STANDBY: return "standby";
    case tribo::msg::CONTROLLER_WAITING: break;
  }
  return "waiting for consistent plant samples";
}

// tribo enable|disable plant|controller: an OperatorRequest, delivered reliably, and the answer read back from
// what the target publishes: the plant's fault bits in its state (latched or not), the controller's state in its
// status (driving or latched). The command succeeds once every addressed axis shows the asked-for state, and says
// why not otherwise. The request is idempotent and sent again every 200 ms meanwhile: the writer may match one
// process's request reader before another's, and a volatile request reaches only the readers matched when it is
// sent.
int request(const std::string& target, bool enable, int axis, const std::vector<std::string>& sets,
            const std::string& qos, double timeout_s) {
  const tribo::Params params = request_params(sets);
  const bool to_plant = target == "plant";
  tribo::dds::Participant participant(params.run.domain_id, qos.empty() ? tribo::dds::default_qos_file() : qos,
                                      "tribo-request", tribo::dds::Security{g_secure_dir, "operator", ""});
  fdds::DataReader* answers =
      to_plant ? participant.reader(tribo::dds::kMachineStateTopic, tribo::dds::kCyclicReaderProfile)
               : participant.reader(tribo::dds::kControllerStatusTopic, tribo::dds::kRecordReaderProfile);
  fdds::DataWriter* writer = participant.writer(tribo::dds::kOperatorRequestTopic, tribo::dds::kRequestWriterProfile);
  if (!wait_matched(writer, 3.0)) {
    std::fprintf(stderr, "tribo: nothing listens for requests on DDS domain %d: is the %s running?\n",
                 params.run.domain_id, target.c_str());
    return 1;
  }
  tribo::msg::OperatorRequest r;
  r.seq(static_cast<std::uint64_t>(std::chrono::system_clock::now().time_since_epoch().count()));
  r.target(to_plant ? tribo::msg::TARGET_PLANT : tribo::msg::TARGET_CONTROLLER);
  r.action(enable ? tribo::msg::ACTION_ENABLE : tribo::msg::ACTION_DISABLE);
  r.axis(axis);
  const std::int64_t sent_ns = tribo::now_ns();
  writer->write(&r);

  // Per addressed axis: whether it is in the asked-for state, and what to say about it.
  struct Seen {
    bool ok = false;
    std::string text;
  };
  std::map<std::uint32_t, Seen> seen;
  auto addressed = [&](std::uint32_t a) { return axis < 0 || a == static_cast<std::uint32_t>(axis); };
  auto read_answers = [&] {
    fdds::SampleInfo info;
    if (to_plant) {
      tribo::msg::MachineState st;
      while (answers->take_next_sample(&st, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data || st.machine() != static_cast<std::uint32_t>(params.run.machine) ||
            st.sample_time_ns() <= sent_ns) {
          continue;
        }
        for (std::uint32_t a = 0; a < st.axes().size(); ++a) {
          if (!addressed(a)) continue;
          const bool latched = (st.axes()[a].fault_flags() & tribo::msg::PLANT_FAULT_LATCHED) != 0;
          seen[a] = {enable ? !latched : latched, latched ? "latched" : "accepting commands"};
        }
      }
      return;
    }
    tribo::msg::ControllerStatusBatch batch;
    while (answers->take_next_sample(&batch, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data || batch.machine() != static_cast<std::uint32_t>(params.run.machine)) continue;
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
                    " consistent samples in a row, " + std::to_string(params.controller.consistent_samples) +
                    " needed; an axis outside its envelope is not enabled: see the controller's log)";
          }
          seen[c.axis()] = {ok_axis, text};
        }
      }
    }
  };
  auto done = [&] {
    if (seen.empty()) return false;
    for (const auto& [a, v] : seen) {
      if (!v.ok) return false;
    }
    return true;
  };
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  auto next_send = std::chrono::steady_clock::now() + std::chrono::milliseconds(200);
  while (!done() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    read_answers();
    if (std::chrono::steady_clock::now() >= next_send && !done()) {
      r.seq(r.seq() + 1);
      writer->write(&r);
      next_send += std::chrono::milliseconds(200);
    }
  }
  if (seen.empty()) {
    std::fprintf(stderr, "tribo: no %s%s within %.0f s: is %s running?\n",
                 to_plant ? "plant state" : "controller cycle", axis < 0 ? "" : (" of axis " + std::to_string(axis)).c_str(),
                 timeout_s, to_plant ? "the plant" : "a plant (the controller cycles on its samples)");
    return 1;
  }
  for (const auto& [a, v] : seen) std::fprintf(stderr, "tribo: %s axis %u: %s\n", target.c_str(), a, v.text.c_str());
  return done() ? 0 : 1;
}

// tribo configure: changes scheme and gains of a running controller. Starts from the configuration the controller
// publishes (latched), applies the options given, sends the request and waits for the new revision.
struct ConfigureOptions {
  int axis = -1;
  std::string scheme;
  std::optional<double> kp, kd, k, mu;
  std::vector<std::string> sets;
  std::string qos;
  double timeout_s = 3.0;
};

int configure(const ConfigureOptions& o) {
  const tribo::Params params = request_params(o.sets);
  if (!o.scheme.empty() && !tribo::scheme_from_name(o.scheme)) {
    std::fprintf(stderr, "tribo: scheme '%s' is not one of none|constant|position|asymmetric\n", o.scheme.c_str());
    return 1;
  }
  tribo::dds::Participant participant(params.run.domain_id, o.qos.empty() ? tribo::dds::default_qos_file() : o.qos,
                                      "tribo-configure", tribo::dds::Security{g_secure_dir, "operator", ""});
  fdds::DataReader* active = participant.reader(tribo::dds::kControllerConfigTopic, tribo::dds::kLatchedReaderProfile);
  fdds::DataWriter* writer = participant.writer(tribo::dds::kConfigRequestTopic, tribo::dds::kRequestWriterProfile);
  std::map<std::uint32_t, tribo::msg::ControllerConfig> current;
  auto read_configs = [&] {
    tribo::msg::ControllerConfig c;
    fdds::SampleInfo info;
    while (active->take_next_sample(&c, &info) == ReturnCode_t::RETCODE_OK) {
      if (info.valid_data && (o.axis < 0 || c.axis() == static_cast<std::uint32_t>(o.axis))) current[c.axis()] = c;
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
  // Latched samples arrive shortly after matching; give every axis a moment to show up.
  until(o.timeout_s, [&] { return !current.empty(); });
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  read_configs();
  if (current.empty()) {
    std::fprintf(stderr, "tribo: no controller configuration%s on DDS domain %d: is tribo-controller running?\n",
                 o.axis < 0 ? "" : (" for axis " + std::to_string(o.axis)).c_str(), params.run.domain_id);
    return 1;
  }
  if (!wait_matched(writer, 3.0)) {
    std::fprintf(stderr, "tribo: the controller does not listen for configuration requests\n");
    return 1;
  }
  std::map<std::uint32_t, std::uint64_t> before;
  for (auto [a, c] : current) {
    before[a] = c.revision();
    if (!o.scheme.empty()) c.scheme(tribo::dds::to_msg(*tribo::scheme_from_name(o.scheme)));
    if (o.kp) c.kp_n_per_m(*o.kp);
    if (o.kd) c.kd_n_s_per_m(*o.kd);
    if (o.k) c.observer_k(*o.k);
    if (o.mu) c.observer_mu(*o.mu);
    writer->write(&c);
  }
  writer->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(3, 0));
  const bool applied = until(o.timeout_s, [&] {
    for (const auto& [a, rev] : before) {
      if (current[a].revision() <= rev) return false;
    }
    return true;
  });
  for (const auto& [a, c] : current) {
    if (c.revision() > before[a]) {
      std::fprintf(stderr, "tribo: axis %u: revision %llu in effect: scheme %s, Kp %g N/m, Kd %g N s/m, k %g, mu %g\n",
                   a, static_cast<unsigned long long>(c.revision()),
                   tribo::scheme_name(tribo::dds::from_msg(c.scheme())), c.kp_n_per_m(), c.kd_n_s_per_m(),
                   c.observer_k(), c.observer_mu());
    } else {
      std::fprintf(stderr, "tribo: axis %u: not applied within %.0f s: the controller refused it (its log says why) "
                   "or runs no cycles (no plant)\n", a, o.timeout_s);
    }
  }
  return applied ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tribo: position-dependent friction compensation for ballscrew tables, over DDS"};
  app.require_subcommand(1);

  std::vector<std::string> configs;
  std::string out, qos;
  std::vector<std::string> sets;
  double duration = -1.0;
  bool no_monitor = false, raw_topics = false, standby = false;
  std::string plant = "sim";
  auto* up_cmd = app.add_subcommand("up", "start monitor, controller and plant-sim on this host; Ctrl-C stops all");
  up_cmd->add_option("--config", configs, "YAML parameter file; repeatable, later files override earlier ones")
      ->check(CLI::ExistingFile);
  up_cmd->add_option("--set", sets, "override one parameter: section.key=value (repeatable)");
  up_cmd->add_option("--duration", duration, "run this many seconds, then stop (default: run.duration_s; 0: forever)");
  up_cmd->add_option("--out", out, "run directory (default: run.out_dir)");
  up_cmd->add_flag("--no-monitor", no_monitor, "start controller and plant only");
  up_cmd->add_flag("--standby", standby, "also start a hot standby controller (controller.role=standby)");
  up_cmd->add_option("--plant", plant, "sim (tribo-plant-sim), bridge (tribo-drive-bridge to the drive in drive.*), "
                     "virtual-drive (the bridge and tribo-virtual-drive)")
      ->check(CLI::IsMember({"sim", "bridge", "virtual-drive"}));
  up_cmd->add_option("--qos", qos, "Fast DDS QoS file for all three (default: qos.xml in tribo's share directory)")->check(CLI::ExistingFile);
  up_cmd->add_option("--secure", g_secure_dir, "DDS-Security for every process: the key directory of `tribo keys init`");
  up_cmd->add_flag("--raw-topics", raw_topics, "the monitor also logs MachineState and MachineCommand (costs latency)");

  std::string report_dir;
  auto* report_cmd = app.add_subcommand("report", "rebuild summary.json and plots of a run directory");
  report_cmd->add_option("dir", report_dir, "run directory holding record.csv")->required()->check(CLI::ExistingDirectory);

  auto* params_cmd = app.add_subcommand("params", "print every parameter: key, default, unit, range, meaning");

  std::string target = "plant";
  int axis = -1;
  std::vector<std::string> request_sets;
  double request_timeout_s = 3.0;
  auto* enable_cmd = app.add_subcommand(
      "enable", "clear a latched fault: the plant accepts commands again / the controller takes the plant writing now");
  auto* disable_cmd = app.add_subcommand("disable", "zero force now, latched until `tribo enable`");
  for (auto* c : {enable_cmd, disable_cmd}) {
    c->add_option("target", target, "plant or controller")->check(CLI::IsMember({"plant", "controller"}));
    c->add_option("--axis", axis, "one axis (default: all)");
    c->add_option("--timeout", request_timeout_s, "seconds to wait for the controller's answer (default 3)");
    c->add_option("--set", request_sets, "parameter override, e.g. run.domain_id=3 (repeatable)");
    c->add_option("--qos", qos, "Fast DDS QoS file (default: qos.xml in tribo's share directory)");
    c->add_option("--secure", g_secure_dir, "DDS-Security: the key directory (runs as role 'operator')");
  }

  ConfigureOptions configure_opts;
  auto* configure_cmd = app.add_subcommand(
      "configure", "switch a running controller's scheme and gains (at a cycle boundary, bumpless)");
  configure_cmd->add_option("--axis", configure_opts.axis, "one axis (default: all)");
  configure_cmd->add_option("--scheme", configure_opts.scheme, "none | constant | position | asymmetric");
  configure_cmd->add_option("--kp", configure_opts.kp, "PD position gain, N/m");
  configure_cmd->add_option("--kd", configure_opts.kd, "PD velocity gain, N s/m");
  configure_cmd->add_option("--k", configure_opts.k, "observer gain k of eq. (7)");
  configure_cmd->add_option("--mu", configure_opts.mu, "observer exponent mu of eq. (7)");
  configure_cmd->add_option("--set", configure_opts.sets, "parameter override, e.g. run.domain_id=3 (repeatable)");
  configure_cmd->add_option("--qos", configure_opts.qos, "Fast DDS QoS file (default: qos.xml in tribo's share directory)");
  configure_cmd->add_option("--timeout", configure_opts.timeout_s, "seconds to wait for the new revision (default 3)");
  configure_cmd->add_option("--secure", g_secure_dir, "DDS-Security: the key directory (runs as role 'operator')");

  tribo::bench::LatencyBenchOptions bench;
  auto* bench_cmd = app.add_subcommand("bench", "measure tribo beside the machine's floors");
  bench_cmd->require_subcommand(1);
  auto* latency_cmd = bench_cmd->add_subcommand(
      "latency", "tribo's loop timing beside cyclictest, a bare Fast DDS ping-pong and ddsperf, in one run");
  latency_cmd->add_option("--duration", bench.duration_s, "seconds of the tribo run (default 30)");
  latency_cmd->add_option("--floor-duration", bench.floor_duration_s, "seconds of each floor (default: --duration)");
  latency_cmd->add_flag("--load", bench.load, "run stress-ng on the other core throughout");
  latency_cmd->add_option("--out", bench.out_dir, "output directory (default runs/bench)");
  latency_cmd->add_option("--qos", bench.qos_file, "QoS file for tribo and the ping-pong (default: qos.xml in tribo's share directory)");
  latency_cmd->add_option("--set", bench.sets, "parameter override for tribo (repeatable)");
  latency_cmd->add_option("--label", bench.label, "name of this configuration in the table");
  latency_cmd->add_option("--secure", bench.secure_dirs,
                          "also run tribo with DDS-Security from this key directory (tribo keys init), side by side "
                          "(repeatable: one run per directory, in the order given)");
  std::vector<int> bench_axes{1, 2, 8, 32, 64};
  auto* axes_cmd = bench_cmd->add_subcommand("axes", "the live system with N axes in one controller, for each N");
  axes_cmd->add_option("--axes", bench_axes, "axis counts to run (default 1 2 8 32 64)")->delimiter(',');
  axes_cmd->add_option("--duration", bench.duration_s, "seconds per run (default 30)");
  axes_cmd->add_option("--out", bench.out_dir, "output directory (default runs/bench)");
  axes_cmd->add_option("--qos", bench.qos_file, "QoS file (default: qos.xml in tribo's share directory)");
  axes_cmd->add_option("--set", bench.sets, "parameter override for tribo (repeatable)");

  tribo::calibrate_tool::Options cal;
  auto* calibrate_cmd = app.add_subcommand("calibrate", "measure the friction profile and the screw pitch (paper, section 2)");
  calibrate_cmd->require_subcommand(1);
  auto* breakaway_cmd = calibrate_cmd->add_subcommand(
      "breakaway", "breakaway force at N positions over one pitch, each way, repeated: writes profile.csv");
  auto* pitch_cmd = calibrate_cmd->add_subcommand(
      "pitch", "constant-voltage runs each way; the period of the velocity ripple against position");
  for (auto* c : {breakaway_cmd, pitch_cmd}) {
    c->add_option("--config", cal.config_file, "YAML parameter file (the plant's or the bridge's)")->check(CLI::ExistingFile);
    c->add_option("--set", cal.sets, "parameter override (repeatable)");
    c->add_option("--qos", cal.qos, "Fast DDS QoS file (default: qos.xml in tribo's share directory)");
    c->add_option("--out", cal.out_dir, "output directory (default runs/calibrate)");
    c->add_flag("--offline", cal.offline, "against the plant emulator on a virtual clock (plant.* parameters), no DDS");
    c->add_option("--axis", cal.axis, "axis (default 0)");
    c->add_option("--start", cal.start_m, "first position, m (default: where the table is)");
    c->add_option("--period", cal.period_m, "screw lead, m (default drive.pitch_m)");
    c->add_option("--force-limit", cal.force_limit_n, "never command more, N (default controller.force_limit_n)");
    c->add_option("--motion-threshold", cal.motion_threshold_m, "displacement that counts as motion, m (default 2e-6)");
    c->add_option("--travel-min", cal.travel_min_m, "soft limit, m (default plant.travel_min_m)");
    c->add_option("--travel-max", cal.travel_max_m, "soft limit, m (default plant.travel_max_m)");
    c->add_option("--secure", cal.secure_dir, "DDS-Security: the key directory (runs as role 'calibrate')");
  }
  breakaway_cmd->add_option("--positions", cal.positions, "segments measured over one pitch (default 50)")
      ->check(CLI::Range(2, 1024));
  breakaway_cmd->add_option("--repeats", cal.repeats, "ramps each way at each position (default 3)")->check(CLI::Range(1, 100));
  breakaway_cmd->add_option("--ramp", cal.ramp_n_per_s, "force ramp rate, N/s (default 40)");
  breakaway_cmd->add_option("--creep-speed", cal.creep_speed_mps, "speed of the moves between positions, m/s (default: a segment in 0.2 s, at least 0.005)");
  breakaway_cmd->add_option("--move-timeout", cal.move_timeout_s,
                            "a move between positions that takes longer stops the scan, s (default 2, at least 10 "
                            "segments at the creep speed)");
  breakaway_cmd->add_flag("!--no-publish", cal.publish, "do not publish the profile on the profile topic");
  pitch_cmd->add_option("--distance", cal.distance_m, "distance of each run, m (default 0.05)");
  pitch_cmd->add_option("--drive", cal.drive_n, "constant-voltage force, N (default 1.5 x the breakaway at the start)");
  pitch_cmd->add_option("--damping", cal.damping_n_s_per_m,
                        "back-EMF damping of the constant voltage, N s/m (default from --speed; 0: constant force)");
  pitch_cmd->add_option("--speed", cal.target_speed_mps, "aimed speed for the default damping, m/s (default 0.025)");

  std::string keys_dir, keys_role, keys_protection = "encrypt";
  int keys_days = 365;
  auto* keys_cmd = app.add_subcommand("keys", "DDS-Security artefacts: a CA, an identity per role, signed documents");
  keys_cmd->require_subcommand(1);
  auto* keys_init = keys_cmd->add_subcommand("init", "create a key directory (openssl)");
  keys_init->add_option("dir", keys_dir, "the directory to create")->required();
  keys_init->add_option("--days", keys_days, "validity of the certificates and permissions (default 365)");
  keys_init->add_option("--protection", keys_protection,
                        "encrypt (default): samples and discovery confidential and authentic; sign: authentic only; "
                        "auth: authentication and access control, no per-message protection")
      ->check(CLI::IsMember({"encrypt", "sign", "auth"}));
  auto* keys_check = keys_cmd->add_subcommand("check", "check one role's artefacts as a process does at start-up");
  keys_check->add_option("dir", keys_dir, "the key directory")->required();
  keys_check->add_option("role", keys_role, "the role")->required();

  CLI11_PARSE(app, argc, argv);
  try {
    if (*keys_init) {
      tribo::dds::init_keys(keys_dir, keys_days, keys_protection);
      std::printf("keys: CA, identities and signed documents for");
      for (const auto& g : tribo::dds::role_grants()) std::printf(" %s", g.role);
      std::printf(" in %s (keep ca_key.pem off the machines that run tribo)\n", keys_dir.c_str());
      return 0;
    }
    if (*keys_check) {
      tribo::dds::check_keys(tribo::dds::Security{keys_dir, keys_role, ""});
      std::printf("keys: %s in %s: signed by the CA, granted, within its validity\n", keys_role.c_str(),
                  keys_dir.c_str());
      return 0;
    }
    if (*breakaway_cmd) return tribo::calibrate_tool::run_breakaway(cal);
    if (*pitch_cmd) return tribo::calibrate_tool::run_pitch(cal);
    if (*up_cmd) return up(configs, sets, duration, out, !no_monitor, raw_topics, qos, standby, plant);
    if (*report_cmd) {
      const auto summary = tribo::monitor::write_report(report_dir);
      std::printf("%s", tribo::monitor::summary_table(summary).c_str());
      std::printf("report: %s/summary.json\n", report_dir.c_str());
      return 0;
    }
    if (*enable_cmd || *disable_cmd) {
      return request(target, enable_cmd->parsed(), axis, request_sets, qos, request_timeout_s);
    }
    if (*configure_cmd) return configure(configure_opts);
    if (*latency_cmd) return tribo::bench::run_latency_bench(bench);
    if (*axes_cmd) return tribo::bench::run_axes_bench(bench, bench_axes);
    if (*params_cmd) {
      tribo::print_param_table(std::cout);
      return 0;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tribo: %s\n", e.what());
    return 1;
  }
  return 0;
}
