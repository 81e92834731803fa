#include "tools/bench.hpp"

#include "tools/bench_floors.hpp"
#include "tools/bench_parts.hpp"

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "tools/live_client.hpp"
#include "tribo.h"
#include "tribo/common/data_dir.hpp"
#include "tribo/params/params.hpp"

extern char** environ;

namespace tribo::bench {
namespace fs = std::filesystem;
using nlohmann::json;

json run_tribo(const LatencyBenchOptions& o, const fs::path& dir, const std::string& secure_dir, int machines) {
  std::ostringstream cmd;
  cmd << quote((bin_dir() / "tribo").string()) << " up --duration " << o.duration_s << " --out "
      << quote(dir.string());
  if (machines > 1) cmd << " --machines " << machines;
  // A timing run must run to the end: on a shared VM a stall longer than the 3 ms deadline would latch the
  // controller (controller.plant_loss=latch) and end the measurement; --set can override this.
  cmd << " --set controller.plant_loss=resume";
  for (const auto& s : o.sets) cmd << " --set " << quote(s);
  if (!o.qos_file.empty()) cmd << " --qos " << quote(o.qos_file);
  if (!secure_dir.empty()) cmd << " --secure " << quote(secure_dir);
  cmd << " > " << quote((dir.string() + ".log")) << " 2>&1";
  capture(cmd.str());
  json s;
  if (machines > 1) return s;
  std::ifstream in(dir / "summary.json");
  in >> s;
  return s;
}

json get(const json& j, std::initializer_list<const char*> path) {
  const json* at = &j;
  for (const char* key : path) {
    if (!at->is_object() || !at->contains(key)) return nullptr;
    at = &(*at)[key];
  }
  return *at;
}

std::string cell(const json& v) {
  char b[32];
  if (!v.is_number()) return "–";
  std::snprintf(b, sizeof b, "%.1f", v.get<double>());
  return b;
}

std::string mib(const json& kib) {
  return kib.is_number() ? cell(json(kib.get<double>() / 1024.0)) : cell(kib);
}

namespace {

// What a key directory protects, from its governance: auth (authentication and access control only), sign or
// encrypt; the directory's name if the governance cannot be read.
std::string protection_label(const std::string& dir) {
  std::ifstream in(fs::path(dir) / "governance.xml");
  std::stringstream text;
  text << in.rdbuf();
  const std::string g = text.str();
  const auto at = g.find("<rtps_protection_kind>");
  if (at == std::string::npos) return fs::path(dir).filename().string();
  const std::string kind = g.substr(at + 22, 4);
  if (kind == "NONE") return "auth";
  if (kind == "SIGN") return "sign";
  if (kind == "ENCR") return "encrypt";
  return fs::path(dir).filename().string();
}

std::string ratio(const json& a, const json& b) {
  char buf[32];
  if (!a.is_number() || !b.is_number() || b.get<double>() <= 0.0) return "–";
  std::snprintf(buf, sizeof buf, "%.2f", a.get<double>() / b.get<double>());
  return buf;
}

json client_json(const LiveClientCounts& c) {
  return {{"connected", c.connected}, {"protocol", c.protocol}, {"channels", c.channels},
          {"messages", c.messages}, {"bytes", c.bytes}, {"malformed", c.malformed},
          {"per_topic", c.per_topic}, {"error", c.error}};
}

// The runs with a live-view client beside those without: the first round's timing rows and ratios in the table;
// in the text, per round, what the monitor recorded, what the server sent and dropped and what the client
// received; then the verdict on the goal (issue 18: the client costs the loop's p50 under 5 %, the median over the
// rounds, and loses nothing in any round).
void live_client_lines(const json& rounds, std::ostringstream& table, std::ostringstream& extra) {
  for (const char* metric : {"sensor_to_actuator", "compute"}) {
    const json a = get(rounds[0]["with"], {"timing_us", metric}), b = get(rounds[0]["without"], {"timing_us", metric});
    const std::string name = std::string(metric) == "compute" ? "controller compute" : "sensor to actuator";
    table << "| tribo " << name << ", with a live client | " << cell(get(a, {"p50"})) << " | "
          << cell(get(a, {"p99"})) << " | " << cell(get(a, {"p99_9"})) << " | " << cell(get(a, {"max"})) << " |\n";
    table << "| ratio: " << name << ", with a live client / without | " << ratio(get(a, {"p50"}), get(b, {"p50"}))
          << " | " << ratio(get(a, {"p99"}), get(b, {"p99"})) << " | " << ratio(get(a, {"p99_9"}), get(b, {"p99_9"}))
          << " | " << ratio(get(a, {"max"}), get(b, {"max"})) << " |\n";
  }
  auto count = [](const json& v) { return v.is_number() ? v.dump() : std::string("–"); };
  std::vector<double> costs;
  bool nothing_lost = true;
  for (std::size_t i = 0; i < rounds.size(); ++i) {
    const json& with = rounds[i]["with"];
    const json& without = rounds[i]["without"];
    const json& client = rounds[i]["client"];
    const json sent = get(with, {"live_view", "frames_sent"}), dropped = get(with, {"live_view", "frames_dropped"});
    const json a = get(with, {"timing_us", "sensor_to_actuator", "p50"});
    const json b = get(without, {"timing_us", "sensor_to_actuator", "p50"});
    const bool timed = a.is_number() && b.is_number() && b.get<double>() > 0.0;
    if (timed) costs.push_back(100.0 * (a.get<double>() / b.get<double>() - 1.0));
    nothing_lost = nothing_lost && client.value("connected", false) && get(with, {"record", "samples_lost"}) == 0 &&
                   dropped == 0 && sent.is_number() && client.value("messages", 0ULL) == sent &&
                   client.value("malformed", 0ULL) == 0;
    extra << "round " << i + 1 << ", with a live client (" << client.value("protocol", "")
          << "): sensor-to-actuator p50 " << cell(b) << " -> " << cell(a) << " us; monitor "
          << count(get(with, {"record", "samples_recorded"})) << " cycles recorded, "
          << count(get(with, {"record", "samples_lost"})) << " lost (without: "
          << count(get(without, {"record", "samples_recorded"})) << ", "
          << count(get(without, {"record", "samples_lost"})) << "); live view: " << count(sent) << " frames sent, "
          << count(dropped) << " dropped; the client: " << client.value("channels", 0) << " channels, "
          << client.value("messages", 0) << " messages received (" << client.value("malformed", 0) << " malformed";
    for (const auto& [topic, n] : client["per_topic"].items()) extra << "; " << topic << " " << n.dump();
    extra << ")";
    if (!client.value("error", "").empty()) extra << "; client error: " << client.value("error", "");
    extra << "\n";
  }
  std::sort(costs.begin(), costs.end());
  const double median = costs.empty() ? std::nan("")
                        : costs.size() % 2 ? costs[costs.size() / 2]
                                           : 0.5 * (costs[costs.size() / 2 - 1] + costs[costs.size() / 2]);
  char line[240];
  std::snprintf(line, sizeof line,
                "live client: sensor-to-actuator p50 %+.1f %% (median of %zu alternating round%s; goal: under +5 %%); "
                "nothing lost: %s\n",
                median, costs.size(), costs.size() == 1 ? "" : "s", nothing_lost ? "yes" : "no");
  extra << line;
}

}  // namespace

int run_latency_bench(const LatencyBenchOptions& o) {
  const double floor_s = o.floor_duration_s < 0 ? o.duration_s : o.floor_duration_s;
  // From a checkout, what the bench runs beside tribo is installed first; an installed tribo says what is missing.
  if (const auto src = tribo::source_tree()) capture(quote((*src / "scripts" / "install-deps").string()) + " --bench >&2");
  Params params;
  for (const auto& s : o.sets) set_param(s, params);
  validate(params);
  const int prio = params.rt.controller_priority, cpu = params.rt.controller_cpu;
  const int period_us = static_cast<int>(std::lround(params.rt.period_s * 1e6));
  const int domain = params.run.domain_id + 1;  // the floors stay off tribo's domain
  const fs::path out(o.out_dir);
  fs::create_directories(out);

  pid_t load = -1;
  if (o.load) {
    const int other = cpu == 0 ? 1 : 0;
    const double total = o.duration_s + 3 * floor_s + 60;
    load = start("exec stress-ng --cpu 1 --taskset " + std::to_string(other) + " --timeout " +
                 std::to_string(static_cast<int>(total)) + " >/dev/null 2>&1");
    std::fprintf(stderr, "[bench] stress-ng loading CPU %d\n", other);
  }
  json result;
  try {
    std::fprintf(stderr, "[bench] cyclictest %.0f s (FIFO %d, CPU %d, %d us)\n", floor_s, prio, cpu, period_us);
    result["cyclictest"] = run_cyclictest(floor_s, prio, cpu, period_us);
    std::fprintf(stderr, "[bench] bare Fast DDS ping-pong %.0f s\n", floor_s);
    result["fastdds_pingpong"] = run_pingpong(floor_s, prio, cpu, domain, o.qos_file);
    msg::MachineState one_axis;  // the loop's state sample of a machine of one axis, as the bench runs it
    one_axis.axes().resize(1);
    const std::size_t payload = msg::MachineState::getCdrSerializedSize(one_axis);
    std::fprintf(stderr, "[bench] ddsperf ping/pong %.0f s, %zu bytes\n", floor_s, payload);
    result["ddsperf"] = run_ddsperf(floor_s, prio, cpu, domain + 1, payload);
    std::fprintf(stderr, "[bench] tribo up %.0f s\n", o.duration_s);
    const json s = run_tribo(o, out / "tribo");
    result["tribo"] = s;
    result["tribo_secure"] = json::array();
    for (std::size_t i = 0; i < o.secure_dirs.size(); ++i) {
      const std::string label = protection_label(o.secure_dirs[i]);
      std::fprintf(stderr, "[bench] tribo up %.0f s with DDS-Security (%s, %s)\n", o.duration_s, label.c_str(),
                   o.secure_dirs[i].c_str());
      json run = run_tribo(o, out / ("tribo-secure-" + std::to_string(i + 1) + "-" + label), o.secure_dirs[i]);
      result["tribo_secure"].push_back({{"label", label}, {"dir", o.secure_dirs[i]}, {"summary", run}});
    }
    // With a live client: alternate runs without and with it (the first without is the plain run above), so
    // that the host's drift over the bench falls on both sides alike; the verdict takes the median ratio.
    result["live_client_rounds"] = json::array();
    for (int round = 0; o.live_client && round < std::max(1, o.live_rounds); ++round) {
      const std::string n = std::to_string(round + 1);
      json without = result["tribo"];
      if (round > 0) {
        std::fprintf(stderr, "[bench] round %s: tribo up %.0f s\n", n.c_str(), o.duration_s);
        without = run_tribo(o, out / ("tribo-" + n));
      }
      std::fprintf(stderr, "[bench] round %s: tribo up %.0f s with a live-view client on port %d\n", n.c_str(),
                   o.duration_s, params.run.live.foxglove_port);
      LiveClient client(params.run.live.foxglove_port);
      const json with = run_tribo(o, out / ("tribo-live-client-" + n));
      client.stop();
      result["live_client_rounds"].push_back(
          {{"without", without}, {"with", with}, {"client", client_json(client.counts())}});
    }
  } catch (...) {
    stop(load);
    throw;
  }
  stop(load);

  // A measurement that produced nothing shows as "–" rather than stopping the report.
  auto object_or_empty = [](const json& j) { return j.is_object() ? j : json::object(); };
  const json t = object_or_empty(result["tribo"].value("timing_us", json()));
  const json cyc = object_or_empty(result["cyclictest"]);
  const json pp = object_or_empty(result["fastdds_pingpong"]);
  const json dp = object_or_empty(result["ddsperf"]);
  std::ostringstream table;
  table << "| " << (o.label.empty() ? "measure" : o.label) << (o.load ? " (with load)" : "")
        << " | p50 us | p99 us | p99.9 us | max us |\n|---|---:|---:|---:|---:|\n";
  auto field = [](const json& j, const char* key) { return j.is_object() ? j.value(key, json()) : json(); };
  auto row = [&](const char* name, const json& j) {
    table << "| " << name << " | " << cell(field(j, "p50")) << " | " << cell(field(j, "p99")) << " | "
          << cell(field(j, "p99_9")) << " | " << cell(field(j, "max")) << " |\n";
  };
  row("tribo controller wake-up (state published -> cycle start)", field(t, "controller_wake_latency"));
  row("tribo plant clock wake-up", field(t, "plant_wake_latency"));
  row("tribo sensor to actuator (whole loop)", field(t, "sensor_to_actuator"));
  row("tribo controller compute", field(t, "compute"));
  row("cyclictest (timer floor)", cyc);
  row("bare Fast DDS ping-pong round trip", pp);
  row("ddsperf ping-pong round trip (Cyclone DDS)", dp);
  auto ratios = [&](const char* name, const json& a, const json& b) {
    table << "| " << name << " | " << ratio(field(a, "p50"), field(b, "p50")) << " | "
          << ratio(field(a, "p99"), field(b, "p99")) << " | " << ratio(field(a, "p99_9"), field(b, "p99_9")) << " | "
          << ratio(field(a, "max"), field(b, "max")) << " |\n";
  };
  ratios("ratio: controller wake-up / cyclictest", field(t, "controller_wake_latency"), cyc);
  ratios("ratio: plant clock wake-up / cyclictest", field(t, "plant_wake_latency"), cyc);
  ratios("ratio: sensor to actuator / Fast DDS ping-pong", field(t, "sensor_to_actuator"), pp);
  ratios("ratio: sensor to actuator / ddsperf", field(t, "sensor_to_actuator"), dp);
  for (const json& variant : result["tribo_secure"]) {
    const std::string with = "with DDS-Security (" + variant["label"].get<std::string>() + ")";
    const json ts = object_or_empty(variant["summary"].value("timing_us", json()));
    row(("tribo sensor to actuator, " + with).c_str(), field(ts, "sensor_to_actuator"));
    row(("tribo controller compute, " + with).c_str(), field(ts, "compute"));
    ratios(("ratio: sensor to actuator, " + with + " / without").c_str(), field(ts, "sensor_to_actuator"),
           field(t, "sensor_to_actuator"));
    ratios(("ratio: controller compute, " + with + " / without").c_str(), field(ts, "compute"), field(t, "compute"));
  }
  const json res = object_or_empty(result["tribo"].value("resources", json()));
  const json rec = object_or_empty(result["tribo"].value("record", json()));
  std::ostringstream extra;
  auto num = [](const json& v) { return v.is_number() ? v.dump() : std::string("–"); };
  if (res.is_object()) {
    for (const char* who : {"controller", "plant"}) {
      const json r = field(res, who);
      if (!r.is_object()) continue;
      char line[256];
      std::snprintf(line, sizeof line,
                    "%s: %.2f %% of one core; RSS %.0f KiB after warm-up, %.0f KiB max, %.0f KiB at end; "
                    "%.0f minor faults after warm-up\n",
                    who, r["cpu_percent_of_one_core"].get<double>(), r["rss_kib_after_warmup"].get<double>(),
                    r["rss_kib_max_after_warmup"].get<double>(), r["rss_kib_at_end"].get<double>(),
                    r["minor_faults_after_warmup"].get<double>());
      extra << line;
    }
  }
  extra << "monitor: " << num(field(rec, "samples_recorded")) << " cycles recorded, " << num(field(rec, "samples_lost"))
        << " lost; plant: " << num(field(t, "plant_commands_missed")) << " periods without their command ("
        << num(field(t, "plant_commands_missed_plant_late")) << " when its own clock woke over half a period late, "
        << num(field(t, "plant_commands_missed_plant_on_time")) << " on time); controller: "
        << num(field(t, "controller_deadline_misses")) << " deadline misses, "
        << num(field(result["tribo"], "controller_cycle_allocations")) << " allocations in cycles\n";
  for (const json& variant : result["tribo_secure"]) {
    const json& sec = variant["summary"];
    const json ts = object_or_empty(sec.value("timing_us", json()));
    auto pct = [](const json& v) {
      char b[32];
      std::snprintf(b, sizeof b, "%.2f", v.is_number() ? v.get<double>() : std::nan(""));
      return std::string(b);
    };
    extra << "with DDS-Security (" << variant["label"].get<std::string>() << "): controller "
          << pct(get(sec, {"resources", "controller", "cpu_percent_of_one_core"})) << " % and plant "
          << pct(get(sec, {"resources", "plant", "cpu_percent_of_one_core"})) << " % of one core; monitor: "
          << num(get(sec, {"record", "samples_recorded"})) << " cycles recorded, "
          << num(get(sec, {"record", "samples_lost"})) << " lost; plant: " << num(field(ts, "plant_commands_missed"))
          << " periods without their command; controller: " << num(field(ts, "controller_deadline_misses"))
          << " deadline misses, " << num(field(sec, "controller_cycle_allocations")) << " allocations in cycles\n";
  }
  if (!result["live_client_rounds"].empty()) live_client_lines(result["live_client_rounds"], table, extra);
  result["table"] = table.str();
  result["resources_text"] = extra.str();
  result["options"] = {{"duration_s", o.duration_s}, {"floor_duration_s", floor_s}, {"load", o.load},
                       {"qos", o.qos_file}, {"sets", o.sets}, {"priority", prio}, {"cpu", cpu},
                       {"period_us", period_us}};
  std::ofstream(out / "bench.json") << result.dump(2) << "\n";
  std::printf("%s\n%s", table.str().c_str(), extra.str().c_str());
  std::printf("bench: %s/bench.json, tribo run: %s/tribo\n", o.out_dir.c_str(), o.out_dir.c_str());
  return 0;
}

}  // namespace tribo::bench
