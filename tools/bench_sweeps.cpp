// `tribo bench axes`, `tribo bench lockstep` and `tribo bench fleet`: the live system run once per axis count or
// machine count (tools/bench.hpp).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "tools/bench.hpp"
#include "tools/bench_floors.hpp"
#include "tools/bench_parts.hpp"
#include "tribo/params/params.hpp"

namespace tribo::bench {
namespace fs = std::filesystem;
using nlohmann::json;

int run_axes_bench(const LatencyBenchOptions& o, const std::vector<int>& axes) {
  Params params;
  for (const auto& s : o.sets) set_param(s, params);
  validate(params);
  const double half_period_us = 0.5 * params.rt.period_s * 1e6;
  const fs::path out(o.out_dir);
  fs::create_directories(out);
  json result = json::array();
  std::ostringstream table;
  table << "| axes | tick compute p50 / p99.9 us | tick round p50 us | p99 us | p99.9 us | max us | controller CPU % "
           "| plant CPU % | controller / plant resident MB | minor faults after warm-up | "
           "plant periods without command | status rows lost |\n"
           "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  int largest_ok = 0;
  bool passing = true;
  for (int n : axes) {
    LatencyBenchOptions run = o;
    run.sets.push_back("run.axes=" + std::to_string(n));
    std::fprintf(stderr, "[bench] tribo up, %d axes, %.0f s\n", n, o.duration_s);
    const json s = run_tribo(run, out / ("axes_" + std::to_string(n)));
    // With one axis the round is the axis's own sensor-to-actuator latency.
    const json round = get(s, {"timing_us", n > 1 ? "sensor_to_actuator_all_axes" : "sensor_to_actuator"});
    const json lost = get(s, {"record", "samples_lost"});
    table << "| " << n << " | " << cell(get(s, {"timing_us", "compute", "p50"})) << " / "
          << cell(get(s, {"timing_us", "compute", "p99_9"})) << " | " << cell(get(round, {"p50"})) << " | "
          << cell(get(round, {"p99"})) << " | " << cell(get(round, {"p99_9"})) << " | " << cell(get(round, {"max"}))
          << " | " << cell(get(s, {"resources", "controller", "cpu_percent_of_one_core"})) << " | "
          << cell(get(s, {"resources", "plant", "cpu_percent_of_one_core"})) << " | "
          << mib(get(s, {"resources", "controller", "rss_kib_max_after_warmup"})) << " / "
          << mib(get(s, {"resources", "plant", "rss_kib_max_after_warmup"})) << " | "
          << get(s, {"resources", "controller", "minor_faults_after_warmup"}).dump() << " / "
          << get(s, {"resources", "plant", "minor_faults_after_warmup"}).dump() << " | "
          << get(s, {"timing_us", "plant_commands_missed"}).dump() << " | " << lost.dump() << " |\n";
    const json p999 = get(round, {"p99_9"});
    const bool ok = p999.is_number() && p999.get<double>() < half_period_us && lost.is_number() && lost == 0;
    if (ok && passing) largest_ok = n;  // counts are run in the order given, smallest first
    passing = passing && ok;
    result.push_back({{"axes", n}, {"timing_us", get(s, {"timing_us"})}, {"resources", get(s, {"resources"})},
                      {"record", get(s, {"record"})}});
  }
  std::ostringstream verdict;
  verdict << "largest N measured with the tick round's p99.9 under half a period (" << half_period_us
          << " us) and no status row lost: " << (largest_ok ? std::to_string(largest_ok) : std::string("none")) << "\n";
  std::ofstream(out / "axes.json") << json{{"runs", result}, {"table", table.str()}, {"verdict", verdict.str()}}.dump(2)
                                   << "\n";
  std::printf("%s\n%s", table.str().c_str(), verdict.str().c_str());
  return 0;
}

int run_lockstep_bench(const LatencyBenchOptions& o, const std::vector<int>& axes) {
  const fs::path out(o.out_dir);
  fs::create_directories(out);
  json result = json::array();
  std::ostringstream table;
  table << "| axes | ticks | wall s | ticks per second | times real time | ticks without their command | status rows "
           "lost |\n|---:|---:|---:|---:|---:|---:|---:|\n";
  const std::regex line("after ([0-9]+) lockstep ticks .* in ([0-9.]+) s of wall time .*, ([0-9]+) of them without");
  for (int n : axes) {
    const fs::path dir = out / ("lockstep_" + std::to_string(n));
    std::ostringstream cmd;
    cmd << quote((bin_dir() / "tribo").string()) << " up --lockstep --duration " << o.duration_s << " --out "
        << quote(dir.string()) << " --set run.axes=" << n;
    for (const auto& s : o.sets) cmd << " --set " << quote(s);
    if (!o.qos_file.empty()) cmd << " --qos " << quote(o.qos_file);
    cmd << " > " << quote(dir.string() + ".log") << " 2>&1";
    std::fprintf(stderr, "[bench] tribo up --lockstep, %d axes, %.0f s of plant time\n", n, o.duration_s);
    capture(cmd.str());
    std::ifstream log(dir.string() + ".log");
    std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
    std::smatch m;
    json s;
    std::ifstream(dir / "summary.json") >> s;
    const json lost = get(s, {"record", "samples_lost"});
    if (!std::regex_search(text, m, line)) {
      table << "| " << n << " | – | – | – | – | – | " << lost.dump() << " |\n";
      result.push_back({{"axes", n}, {"error", "no lockstep summary in " + dir.string() + ".log"}});
      continue;
    }
    const double ticks = std::stod(m[1]), wall_s = std::stod(m[2]), timeouts = std::stod(m[3]);
    const double rate = ticks / wall_s, period_s = Params{}.rt.period_s;
    char row[256];
    std::snprintf(row, sizeof row, "| %d | %.0f | %.2f | %.0f | %.1f | %.0f | %s |\n", n, ticks, wall_s, rate,
                  rate * period_s, timeouts, lost.dump().c_str());
    table << row;
    result.push_back({{"axes", n}, {"ticks", ticks}, {"wall_s", wall_s}, {"ticks_per_s", rate},
                      {"timeouts", timeouts}, {"rows_lost", lost}});
  }
  std::ofstream(out / "lockstep.json") << json{{"runs", result}, {"table", table.str()}}.dump(2) << "\n";
  std::printf("%s", table.str().c_str());
  return 0;
}

int run_fleet_bench(const LatencyBenchOptions& o, const std::vector<int>& machines, int axes) {
  const fs::path out(o.out_dir);
  fs::create_directories(out);
  LatencyBenchOptions run = o;
  run.sets.push_back("run.axes=" + std::to_string(axes));
  run.sets.push_back("run.foxglove_port=0");  // the loops measured, with no live view serving
  const char* round_key = axes > 1 ? "sensor_to_actuator_all_axes" : "sensor_to_actuator";
  // What a hand-off between processes costs on the plant's CPU, the price of sharing a core (docs/timing.md).
  Params params;
  for (const auto& s : run.sets) set_param(s, params);
  validate(params);
  const int cpus = static_cast<int>(std::thread::hardware_concurrency());
  const int cpu = params.rt.plant_cpu >= 0 && params.rt.plant_cpu < cpus ? params.rt.plant_cpu : 0;
  std::fprintf(stderr, "[bench] hand-offs between threads and between processes on CPU %d\n", cpu);
  const json switches = run_switch_floor(cpu, params.rt.plant_priority, 2000, 5);
  // One machine alone, before and after the fleets: the host drifts, and the ratio is to what it did meanwhile.
  std::vector<json> alone;
  auto run_alone = [&](const char* when) {
    std::fprintf(stderr, "[bench] one machine alone (%s), %d axes, %.0f s\n", when, axes, o.duration_s);
    alone.push_back(run_tribo(run, out / (std::string("alone_") + when)));
  };
  run_alone("before");
  std::vector<std::pair<int, std::vector<json>>> fleets;
  for (int n : machines) {
    std::fprintf(stderr, "[bench] tribo up --machines %d, %d axes each, %.0f s\n", n, axes, o.duration_s);
    const fs::path dir = out / ("fleet_" + std::to_string(n));
    std::vector<json> summaries;
    if (n == 1) {
      summaries.push_back(run_tribo(run, dir));
    } else {
      run_tribo(run, dir, "", n);
      for (int m = 0; m < n; ++m) {
        json s;
        std::ifstream in(dir / ("machine-" + std::to_string(m)) / "summary.json");
        if (in) in >> s;
        summaries.push_back(s);
      }
    }
    fleets.emplace_back(n, summaries);
  }
  run_alone("after");
  std::vector<double> alone_p50s;
  for (const json& s : alone) {
    const json p50 = get(s, {"timing_us", round_key, "p50"});
    if (p50.is_number()) alone_p50s.push_back(p50.get<double>());
  }
  const bool alone_both = alone_p50s.size() == 2;
  const double alone_p50 = alone_both ? 0.5 * (alone_p50s[0] + alone_p50s[1]) : 0.0;
  const double alone_low = alone_both ? std::min(alone_p50s[0], alone_p50s[1]) : 0.0;
  const double alone_high = alone_both ? std::max(alone_p50s[0], alone_p50s[1]) : 0.0;
  std::ostringstream table;
  table << "| machines | machine | tick round p50 us | p99 us | p99.9 us | p50 / alone | plant periods without command "
           "| status rows lost |\n|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  auto row = [&](const std::string& n, const std::string& m, const json& s) {
    const json round = get(s, {"timing_us", round_key});
    const json p50 = get(round, {"p50"});
    char ratio[16] = "–";
    if (p50.is_number() && alone_p50 > 0) std::snprintf(ratio, sizeof ratio, "%.2f", p50.get<double>() / alone_p50);
    table << "| " << n << " | " << m << " | " << cell(get(round, {"p50"})) << " | " << cell(get(round, {"p99"}))
          << " | " << cell(get(round, {"p99_9"})) << " | "
          << ratio << " | "
          << get(s, {"timing_us", "plant_commands_missed"}).dump() << " | " << get(s, {"record", "samples_lost"}).dump()
          << " |\n";
  };
  row("1 alone", "before", alone.front());
  json result = json::array();
  double worst_p50 = 0.0;   // the slowest machine of every fleet
  bool whole = alone_both;  // every machine measured, no status row lost
  for (const auto& [n, summaries] : fleets) {
    for (std::size_t m = 0; m < summaries.size(); ++m) {
      const json& s = summaries[m];
      row(std::to_string(n), std::to_string(m), s);
      const json p50 = get(s, {"timing_us", round_key, "p50"});
      const json lost = get(s, {"record", "samples_lost"});
      whole = whole && p50.is_number() && lost.is_number() && lost == 0;
      if (p50.is_number()) worst_p50 = std::max(worst_p50, p50.get<double>());
      result.push_back({{"machines", n}, {"machine", m}, {"timing_us", get(s, {"timing_us"})},
                        {"record", get(s, {"record"})}});
    }
  }
  row("1 alone", "after", alone.back());
  // Two alone runs more than 15 % apart: the host changed during the bench.
  const bool steady = alone_both && alone_high <= 1.15 * alone_low;
  // Within 1.3 times the mean; when the two alone runs disagree, only what holds against each of them.
  auto within = [&](double alone_us) { return whole && worst_p50 <= 1.3 * alone_us; };
  const char* answer = steady               ? (within(alone_p50) ? "yes" : "no")
                       : within(alone_low)  ? "yes"
                       : !within(alone_high) ? "no"
                                             : "not known";
  std::ostringstream verdict;
  verdict << "one machine alone: tick round p50 " << cell(json(alone_p50))
          << " us (mean of the runs before and after); every machine of every fleet within 1.3 times that, no status "
             "row lost: " << answer << "\n";
  if (alone_both && !steady) {
    char apart[320];
    std::snprintf(apart, sizeof apart,
                  "the two runs alone differ by %.2f times (%.1f and %.1f us): the host changed during the bench; the "
                  "answer holds against each of them, or is not known; run it again\n",
                  alone_high / alone_low, alone_low, alone_high);
    verdict << apart;
  }
  char hand_offs[256];
  std::snprintf(hand_offs, sizeof hand_offs,
                "a hand-off on CPU %d (a token round a ring of pipes%s), us: between 2 threads %.1f, 2 processes %.1f, "
                "4 processes (two machines' plants and controllers) %.1f\n",
                cpu, switches.value("fifo", false) ? ", SCHED_FIFO" : "", switches.value("threads_2", 0.0),
                switches.value("processes_2", 0.0), switches.value("processes_4", 0.0));
  std::ofstream(out / "fleet.json") << json{{"axes", axes}, {"alone", alone}, {"runs", result},
                                            {"hand_off_us", switches}, {"alone_steady", steady},
                                            {"table", table.str()}, {"verdict", verdict.str()}}.dump(2)
                                    << "\n";
  std::printf("%s\n%s%s", table.str().c_str(), verdict.str().c_str(), hand_offs);
  return 0;
}

}  // namespace tribo::bench
