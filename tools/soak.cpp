#include "tools/soak.hpp"

#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <regex>
#include <sstream>
#include <thread>

#include "tools/supervisor.hpp"
#include "tribo/params/params.hpp"
#include "tribo/common/rt.hpp"
#include "tribo/common/signals.hpp"
#include "tribo/common/time.hpp"
#include "tribo/common/vocabulary.hpp"
#include "tribo/monitor/record.hpp"

namespace tribo::soak {
namespace {
namespace fs = std::filesystem;
using json = nlohmann::json;

enum class Victim { plant, active, standby, monitor };
enum class Kind { kill, stop, restart };
const char* name(Victim v) {
  switch (v) {
    case Victim::plant: return "plant";
    case Victim::active: return "active controller";
    case Victim::standby: return "standby controller";
    case Victim::monitor: return "monitor";
  }
  return "?";
}
const char* name(Kind k) {
  switch (k) {
    case Kind::kill: return "kill -9 and restart";
    case Kind::stop: return "SIGSTOP";
    case Kind::restart: return "restart";
  }
  return "?";
}

struct Fault {
  Victim victim;
  Kind kind;
  double stop_ms = 0.0;        // SIGSTOP: how long
  std::int64_t at_ns = 0;      // CLOCK_MONOTONIC, as the plant stamps its samples
  double at_tod_s = 0.0;       // local time of day, as the logs stamp their lines
  std::int64_t enabled_ns = 0; // when the operator's enables had returned
  int enable_controller = -1, enable_plant = -1;  // their exit codes
};

void sleep_s(double s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(s);
  while (!stop_requested() && std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

// The log's lines of `process` at or after `from_s` (time of day) holding `text`, with their time.
std::vector<std::pair<double, std::string>> log_lines(const std::string& log, const std::string& process,
                                                      const std::string& text, double from_s, double until_s) {
  std::ifstream in(log);
  std::string line;
  const std::regex re("^\\[(\\d+):(\\d+):([0-9.]+)\\] \\[" + process + "\\] \\[[a-z]+\\] (.*)$");
  std::smatch m;
  std::vector<std::pair<double, std::string>> out;
  while (std::getline(in, line)) {
    if (line.find(text) == std::string::npos || !std::regex_search(line, m, re)) continue;
    const double at = std::stod(m[1]) * 3600.0 + std::stod(m[2]) * 60.0 + std::stod(m[3]);
    if (at >= from_s && at < until_s) out.emplace_back(at, m[4]);
  }
  return out;
}

}  // namespace

int run_soak(const SoakOptions& o) {
  if (!(o.duration_s > 0.0 && o.min_gap_s > 0.0 && o.max_gap_s >= o.min_gap_s)) {
    throw std::invalid_argument("soak: give --duration > 0 and 0 < --min-gap <= --max-gap (seconds)");
  }
  Params params;
  params.controller.supervisor.plant_loss = control::PlantLoss::resume;
  for (const auto& f : o.configs) load_params_yaml(f, params);
  for (const auto& s : o.sets) set_param(s, params);
  validate(params);
  const double period_ms = params.rt.period_s * 1e3;
  const fs::path out(o.out_dir);
  fs::remove_all(out);
  fs::create_directories(out);
  const std::string log = (out / "processes.log").string();
  // A stall of this shared host longer than 3 periods is a plant loss; with plant_loss = latch every one of them
  // (every few seconds on a busy day) would stop the loop until the next fault's enable. Resume drives the same
  // plant again; a new plant and a restarted controller still wait for the operator. --set can override it.
  std::vector<std::string> common{"--set", "controller.plant_loss=resume"};
  for (const auto& f : o.configs) common.insert(common.end(), {"--config", f});
  for (const auto& s : o.sets) common.insert(common.end(), {"--set", s});

  up::Supervisor processes;
  processes.log_to(log);
  int monitors = 0;
  auto start = [&](Victim v, bool restarted) -> up::Child& {
    std::vector<std::string> args = common;
    switch (v) {
      case Victim::monitor:
        args.insert(args.end(), {"--no-report", "--out", (out / ("monitor-" + std::to_string(monitors++))).string()});
        return processes.start("tribo-monitor", args);
      case Victim::plant: return processes.start("tribo-plant-sim", args);
      case Victim::active:
      case Victim::standby:
        if (v == Victim::standby) args.insert(args.end(), {"--set", "controller.role=standby"});
        // A restarted controller waits for the operator, as its systemd unit makes it (install.md).
        if (restarted) args.insert(args.end(), {"--set", "controller.start=enable"});
        return processes.start("tribo-controller", args);
    }
    throw std::logic_error("soak: no such process");
  };
  std::map<Victim, up::Child*> running;
  for (Victim v : {Victim::monitor, Victim::active, Victim::standby, Victim::plant}) {
    running[v] = &start(v, false);
    if (v == Victim::monitor) processes.wait_ready(*running[v], 10.0);
  }
  std::fprintf(stderr, "[soak] %.0f s, a fault every %.0f-%.0f s, seed %llu; processes log to %s\n", o.duration_s,
               o.min_gap_s, o.max_gap_s, static_cast<unsigned long long>(o.seed), log.c_str());

  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> gap(o.min_gap_s, o.max_gap_s), stop_ms(50.0, 500.0);
  std::uniform_int_distribution<int> pick_victim(0, 3), pick_kind(0, 2);
  std::vector<Fault> faults;
  std::uint64_t unplanned = 0;
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(o.duration_s);
  auto operator_enable = [&](const char* target) {
    std::vector<std::string> args{"enable", target, "--timeout", "5"};
    for (const auto& s : o.sets) args.insert(args.end(), {"--set", s});
    up::Child& c = processes.start("tribo", args);
    processes.wait_exit(c);
    return WIFEXITED(c.status) ? WEXITSTATUS(c.status) : 128;
  };
  while (!stop_requested() && std::chrono::steady_clock::now() < end) {
    sleep_s(std::min(gap(rng), std::chrono::duration<double>(end - std::chrono::steady_clock::now()).count()));
    if (stop_requested() || std::chrono::steady_clock::now() >= end) break;
    // A process that ended on its own is an unplanned fault: counted, restarted.
    while (processes.exited() != nullptr) {
    }
    for (auto& [v, c] : running) {
      if (!c->running) {
        ++unplanned;
        std::fprintf(stderr, "[soak] the %s ended on its own (status %d): restarting it\n", name(v), c->status);
        c = &start(v, true);
      }
    }
    Fault f{static_cast<Victim>(pick_victim(rng)), static_cast<Kind>(pick_kind(rng))};
    f.at_ns = tribo::now_ns();
    f.at_tod_s = time_of_day_s();
    up::Child*& c = running[f.victim];
    switch (f.kind) {
      case Kind::kill:
        ::kill(c->pid, SIGKILL);
        processes.wait_exit(*c);
        sleep_s(0.5);
        c = &start(f.victim, true);
        break;
      case Kind::stop:
        f.stop_ms = stop_ms(rng);
        ::kill(c->pid, SIGSTOP);
        std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(f.stop_ms));
        ::kill(c->pid, SIGCONT);
        break;
      case Kind::restart:
        processes.stop(*c, 120.0);
        c = &start(f.victim, true);
        break;
    }
    if (f.victim == Victim::monitor && f.kind != Kind::stop) processes.wait_ready(*c, 10.0);
    std::fprintf(stderr, "[soak] %s of the %s%s\n", name(f.kind), name(f.victim),
                 f.kind == Kind::stop ? (" for " + std::to_string(static_cast<int>(f.stop_ms)) + " ms").c_str() : "");
    // The operator, as after any alarm: a restarted controller and a latched one need the enable.
    sleep_s(2.0);
    f.enable_controller = operator_enable("controller");
    f.enable_plant = operator_enable("plant");
    f.enabled_ns = tribo::now_ns();
    faults.push_back(f);
  }
  std::fprintf(stderr, "[soak] stopping\n");
  processes.stop_all(5.0, 120.0);

  // Every record, in the order the monitors ran.
  std::vector<monitor::RecordRow> rows;
  std::uint64_t lost = 0, recorded = 0;
  bool all_read = true;
  json records = json::array();
  for (int m = 0; m < monitors; ++m) {
    const fs::path file = out / ("monitor-" + std::to_string(m)) / "record.csv";
    if (!fs::exists(file)) continue;
    std::vector<monitor::RecordRow> r;
    try {
      r = monitor::read_record(file.string());
    } catch (const std::exception& e) {
      std::fprintf(stderr, "[soak] %s: %s\n", file.c_str(), e.what());
      all_read = false;
      continue;
    }
    // A lost row is a gap in one controller's status sequence, per axis, within one monitor's record.
    std::map<std::pair<std::uint64_t, std::uint32_t>, std::uint64_t> last;
    std::uint64_t gaps = 0;
    for (const auto& row : r) {
      auto& l = last[{row.controller_id, row.axis}];
      if (l != 0 && row.seq > l + 1) gaps += row.seq - l - 1;
      l = row.seq;
    }
    recorded += r.size();
    lost += gaps;
    records.push_back({{"monitor", m}, {"rows", r.size()}, {"lost", gaps}});
    rows.insert(rows.end(), r.begin(), r.end());
  }
  std::sort(rows.begin(), rows.end(), [](const auto& a, const auto& b) {
    return a.state_sample_time_ns < b.state_sample_time_ns;
  });

  // The plant's clock as the records saw it (a figure, not a check: a busy host starves it too): the ticks with a
  // recorded state against the ticks of the recorded span, in all and in the worst minute (the faults' own outages
  // count as missing).
  std::uint64_t ticks_seen = 0, ticks_spanned = 0;
  double worst_minute_missing = 0.0;
  if (!rows.empty()) {
    const std::int64_t period_ns = tribo::s_to_ns(params.rt.period_s);
    const std::int64_t first_ns = rows.front().state_sample_time_ns;
    std::map<std::int64_t, std::uint64_t> per_minute;  // distinct ticks seen per minute of plant time
    std::int64_t previous = std::numeric_limits<std::int64_t>::min();
    for (const auto& r : rows) {
      if (r.state_sample_time_ns == previous) continue;
      previous = r.state_sample_time_ns;
      ++ticks_seen;
      ++per_minute[(r.state_sample_time_ns - first_ns) / 60'000'000'000];
    }
    ticks_spanned = static_cast<std::uint64_t>((rows.back().state_sample_time_ns - first_ns) / period_ns) + 1;
    const std::uint64_t per_full_minute = static_cast<std::uint64_t>(60'000'000'000 / period_ns);
    const std::int64_t last_minute = (rows.back().state_sample_time_ns - first_ns) / 60'000'000'000;
    for (const auto& [minute, seen] : per_minute) {
      if (minute == last_minute) continue;  // a part of a minute
      worst_minute_missing = std::max(worst_minute_missing, 1.0 - static_cast<double>(seen) / per_full_minute);
    }
  }
  const double ticks_missing = ticks_spanned == 0 ? 0.0 : 1.0 - static_cast<double>(ticks_seen) / ticks_spanned;

  // The envelope: the largest excursion beyond any limit while a controller drove (negative: the smallest margin),
  // the envelope trips (the sample beyond a limit, where the controller stopped the axis), and anything non-finite.
  const auto& c = params.controller.envelope;
  double excursion = -std::numeric_limits<double>::infinity();
  std::string excursion_what = "none";
  std::uint64_t non_finite = 0, trips = 0;
  std::map<std::uint64_t, std::uint32_t> faults_before;  // per controller: its rows interleave with another's
  for (const auto& r : rows) {
    for (double v : {r.setpoint_m, r.position_m, r.velocity_mps, r.error_m, r.pd_force_n, r.friction_estimate_n,
                     r.command_n, r.c_hat, r.applied_force_n}) {
      non_finite += std::isfinite(v) ? 0 : 1;
    }
    const std::uint32_t envelope = r.faults & (kFaultFollowingError | kFaultTravel | kFaultSpeed);
    std::uint32_t& before = faults_before[r.controller_id];
    if (envelope != 0 && (before & envelope) == 0) ++trips;
    before = r.faults;
    if (r.state != ControllerState::active || !r.in_control) continue;
    const std::pair<double, const char*> beyond[] = {
        {std::fabs(r.error_m) - c.following_error_m, "following error"},
        {r.position_m - c.travel_max_m, "travel (high)"},
        {c.travel_min_m - r.position_m, "travel (low)"},
        {std::fabs(r.velocity_mps) - c.max_speed_mps, "speed"}};
    for (const auto& [d, what] : beyond) {
      if (d > excursion) {
        excursion = d;
        excursion_what = what;
      }
    }
  }

  // Each fault: detection and recovery.
  json report = json::array();
  bool all_ok = all_read && lost == 0 && non_finite == 0 && excursion <= 0.0;
  std::ostringstream table;
  table << "| # | fault | detected | loop driven again after the enable | enables (controller / plant) |\n"
           "|---:|---|---|---|---|\n";
  for (std::size_t i = 0; i < faults.size(); ++i) {
    const Fault& f = faults[i];
    const double next_tod = i + 1 < faults.size() ? faults[i + 1].at_tod_s : std::numeric_limits<double>::infinity();
    std::string detected = "-";
    double detect_periods = -1.0;
    if (f.victim == Victim::plant) {
      // The active controller's plant watchdog, in its own words.
      const auto l = log_lines(log, "controller", "plant lost: no state for ", f.at_tod_s, next_tod);
      if (!l.empty()) {
        std::smatch m;
        if (std::regex_search(l.front().second, m, std::regex("no state for ([0-9.]+) ms"))) {
          detect_periods = std::stod(m[1]) / period_ms;
          detected = "plant lost after " + std::string(m[1]) + " ms";
        }
      } else if (f.kind == Kind::stop || f.kind == Kind::kill) {
        detected = "NOT DETECTED";
        all_ok = false;
      }
    } else if (f.victim == Victim::active && f.kind != Kind::restart) {
      // The plant applies the standby's commands: its first row in control after the fault.
      for (const auto& r : rows) {
        if (r.state_sample_time_ns > f.at_ns && r.state == ControllerState::active && r.in_control) {
          detect_periods = static_cast<double>(r.state_sample_time_ns - f.at_ns) * 1e-6 / period_ms;
          std::ostringstream d;
          d << "a controller drove again " << detect_periods << " periods later";
          detected = d.str();
          break;
        }
      }
    } else {
      detected = "nothing to detect in the loop";
    }
    // Recovery: the first active row after the operator's enables returned.
    std::string recovered = "NEVER";
    for (const auto& r : rows) {
      if (r.state_sample_time_ns > f.enabled_ns && r.state == ControllerState::active) {
        std::ostringstream d;
        d << static_cast<double>(r.state_sample_time_ns - f.enabled_ns) * 1e-6 << " ms after";
        recovered = d.str();
        break;
      }
    }
    if (recovered == "NEVER" && i + 1 < faults.size()) all_ok = false;
    table << "| " << i + 1 << " | " << name(f.kind) << " of the " << name(f.victim)
          << (f.kind == Kind::stop ? " (" + std::to_string(static_cast<int>(f.stop_ms)) + " ms)" : "") << " | "
          << detected << " | " << recovered << " | " << f.enable_controller << " / " << f.enable_plant << " |\n";
    report.push_back({{"victim", name(f.victim)}, {"kind", name(f.kind)}, {"stop_ms", f.stop_ms},
                      {"detected", detected}, {"detect_periods", detect_periods}, {"recovered", recovered},
                      {"enable_controller_rc", f.enable_controller}, {"enable_plant_rc", f.enable_plant}});
  }
  std::ostringstream summary;
  summary << faults.size() << " faults, " << unplanned << " unplanned exits; " << recorded << " rows recorded, "
          << lost << " lost while a monitor ran; largest excursion beyond the envelope while driven "
          << excursion * 1e3 << " mm or mm/s (" << excursion_what << "; negative: the smallest margin inside); "
          << trips << " envelope trips (the axis stopped); " << non_finite << " non-finite values; plant ticks "
          << "without a recorded state " << ticks_missing * 100.0 << " % (worst minute " << worst_minute_missing * 100.0
          << " %; faults included); "
          << (all_ok ? "every check held" : "A CHECK FAILED") << "\n";
  std::ofstream(out / "soak.json") << json{{"faults", report},
                                           {"records", records},
                                           {"rows_recorded", recorded},
                                           {"rows_lost", lost},
                                           {"unplanned_exits", unplanned},
                                           {"largest_excursion", excursion},
                                           {"largest_excursion_limit", excursion_what},
                                           {"envelope_trips", trips},
                                           {"non_finite_values", non_finite},
                                           {"plant_ticks_spanned", ticks_spanned},
                                           {"plant_ticks_recorded", ticks_seen},
                                           {"plant_ticks_missing_worst_minute", worst_minute_missing},
                                           {"ok", all_ok}}
                                          .dump(2)
                                   << "\n";
  std::printf("%s\n%s", table.str().c_str(), summary.str().c_str());
  return all_ok ? 0 : 1;
}

}  // namespace tribo::soak
