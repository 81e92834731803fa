// A wrong type published under tribo's command topic (issue 7, item 3), with real processes: while the loop runs,
// tribo-test-foreign writes 300 N every millisecond with an ownership strength above the controller's, first under
// another type name, then under tribo's type name with a shorter layout, with tribo's layout but a boolean byte
// of 2 (fastcdr throws on it), and with a longer layout. The plant never applies
// one of them; each is refused with a counted, logged reason; while the shorter one owns the command stream the
// plant takes the safe action (zero force, stale); and the monitor records the loop in full.
#include <chrono>
#include <regex>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include "harness.hpp"

namespace fs = std::filesystem;
using namespace tribo::test;

namespace {
struct Written {
  long samples = -1;
  double from_ns = 0, to_ns = 0;
};

// "[foreign] short as '...': wrote N samples from A to B ns"
Written written(const std::string& log) {
  std::ifstream in(log);
  std::string line;
  const std::regex re("wrote (\\d+) samples from (\\d+) to (\\d+) ns");
  std::smatch m;
  Written w;
  while (std::getline(in, line)) {
    if (std::regex_search(line, m, re)) w = {std::stol(m[1]), std::stod(m[2]), std::stod(m[3])};
  }
  return w;
}

// The figures of the plant's "refused in all: P participants, E endpoints ..., S samples ... (K of them longer"
// line.
std::vector<long> refused_in_all(const std::string& log) {
  std::ifstream in(log);
  std::string line;
  const std::regex re("refused in all: (\\d+) participants, (\\d+) endpoints of another type, (\\d+) samples .*"
                       "\\((\\d+) of them longer");
  std::smatch m;
  while (std::getline(in, line)) {
    if (std::regex_search(line, m, re)) return {std::stol(m[1]), std::stol(m[2]), std::stol(m[3]), std::stol(m[4])};
  }
  return {};
}
}  // namespace

TEST(ForeignType, NoWrongTypeReachesThePlantEachIsRefusedAndCountedAndTheRecordIsWhole) {
  const fs::path dir = fs::temp_directory_path() / ("tribo_foreign_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string bin = TRIBO_BIN_DIR, test_bin = TRIBO_TEST_BIN_DIR;
  const std::string domain = std::to_string(190 + ::getpid() % 10);
  const std::string log = (dir / "loop.log").string(), plant_log = (dir / "plant.log").string();
  const std::vector<std::string> d{"--set", "run.domain_id=" + domain, "--set", "controller.plant_loss=resume", "--set", "controller.observer_input=applied"};
  auto with = [&](std::vector<std::string> args) {
    args.insert(args.end(), d.begin(), d.end());
    return args;
  };
  const pid_t monitor = spawn(with({bin + "/tribo-monitor", "--raw-topics", "--duration", "15",
                                    "--out", (dir / "run").string()}), log);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const pid_t controller = spawn(with({bin + "/tribo-controller", "--duration", "14.5"}), log);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const pid_t plant = spawn(with({bin + "/tribo-plant-sim", "--duration", "14"}), plant_log);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));

  std::map<std::string, Written> w;
  for (const char* mode : {"other-name", "short", "bad-bool", "long"}) {
    const std::string flog = (dir / (std::string(mode) + ".log")).string();
    EXPECT_EQ(wait_for(spawn({test_bin + "/tribo-test-foreign", "--mode", mode, "--domain", domain, "--duration",
                              "1.5"}, flog)), 0) << mode;
    w[mode] = written(flog);
    ASSERT_GT(w[mode].samples, 0) << mode << ": see " << flog;
  }
  EXPECT_EQ(wait_for(plant), 0) << "see " << plant_log << " (a bad boolean used to end the plant)";
  EXPECT_EQ(wait_for(controller), 0) << "see " << log;
  EXPECT_EQ(wait_for(monitor), 0) << "see " << log;

  // Refused, with the reason, and counted: the other type name at discovery, the other layouts at every sample.
  EXPECT_TRUE(log_has(plant_log, "its type is 'tribo_test::ForeignCommand', the topic carries "
                                 "'tribo::msg::MachineCommand', so DDS does not match it")) << "see " << plant_log;
  EXPECT_TRUE(log_has(plant_log, "times on tribo/machine_command")) << "see " << plant_log;
  const std::vector<long> refused = refused_in_all(plant_log);
  ASSERT_EQ(refused.size(), 4u) << "see " << plant_log;
  EXPECT_EQ(refused[0], 0) << "no security: no participant is refused";
  EXPECT_EQ(refused[1], 1) << "the writer under another type name";
  // The shorter layout reaches tribo's type support, which refuses it at every offer (Fast DDS offers a bad
  // sample more than once: 1.4-2 offers a sample here); the longer one does not fit the reader's preallocated
  // payload and Fast DDS drops it on arrival, logging an error for some of them (about half here), which tribo
  // counts.
  const long oversized = refused[3], guarded = refused[2] - refused[3];
  EXPECT_GE(guarded, (w["short"].samples + w["bad-bool"].samples) / 2)
      << "the shorter layout and the bad boolean refused by tribo's type support";
  EXPECT_GT(oversized, 0) << "the longer layout dropped by Fast DDS, counted from its log";

  // Only the controller drove the plant; while the foreign writer owned the stream, the force was zero.
  const Table s((dir / "run" / "plant_state.csv").string());
  ASSERT_GT(s.rows(), 0u);
  std::set<double> sources;
  for (double id : s["command_source"]) {
    if (id != 0.0) sources.insert(id);
  }
  EXPECT_EQ(sources.size(), 1u) << "one writer drove the plant: the controller";
  // The shorter layout took the stream from the controller (its strength is higher) and was refused at every
  // sample: the plant's watchdog zeroed the force. The longer one was dropped on arrival: the controller kept it.
  constexpr std::uint32_t kStale = 1;
  const double controller_id = sources.empty() ? 0.0 : *sources.begin();
  std::map<std::string, std::size_t> in_window, safe, driven;
  for (std::size_t k = 0; k < s.rows(); ++k) {
    const double t = s["sample_time_ns"][k];
    for (const char* mode : {"short", "long"}) {
      if (t < w[mode].from_ns || t > w[mode].to_ns) continue;
      ++in_window[mode];
      const bool stale = static_cast<std::uint32_t>(s["fault_flags"][k]) & kStale;
      safe[mode] += (stale && s["applied_force_n"][k] == 0.0) ? 1 : 0;
      driven[mode] += s["command_source"][k] == controller_id ? 1 : 0;
    }
  }
  EXPECT_GT(in_window["short"], 0u);
  EXPECT_GT(in_window["long"], 0u);
  // (The foreign writer owns the stream from its match on, a few hundred ms after it starts writing.)
  EXPECT_GT(safe["short"], in_window["short"] / 4) << "zero force while the shorter layout owned the stream";
  EXPECT_GT(driven["long"], in_window["long"] / 2) << "the controller drove the plant through the longer layout";
  // The record in full.
  std::ifstream in(dir / "run" / "summary.json");
  const auto summary = nlohmann::json::parse(in);
  EXPECT_EQ(summary["record"]["samples_lost"].get<int>(), 0);
  if (!HasFailure()) fs::remove_all(dir);
}
