#include "tools/calibrate.hpp"

#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <thread>
#include <type_traits>

#include "tribo/calibrate/breakaway.hpp"
#include "tribo/calibrate/offline.hpp"
#include "tribo/calibrate/pitch.hpp"
#include "tribo/common/params.hpp"
#include "tribo/common/rt.hpp"
#include "tribo/common/signals.hpp"
#include "tribo/dds/node.hpp"
#include "tribo/dds/participant.hpp"
#include "tribo/dds/topics.hpp"
#include "tribo/monitor/report.hpp"
#include "tribo/plant/config.hpp"

namespace tribo::calibrate_tool {
namespace {
namespace fs = std::filesystem;
namespace fdds = eprosima::fastdds::dds;
using nlohmann::json;
constexpr int kCalibrateStrength = 10;

Params load(const Options& o) {
  Params p;
  if (!o.config_file.empty()) load_params_yaml(o.config_file, p);
  for (const auto& s : o.sets) set_param(s, p);
  validate(p);
  if (o.axis < 0 || o.axis >= p.run.axes) throw std::invalid_argument("--axis must name one of the run.axes axes");
  return p;
}

// What the live cycle calls: a breakaway scan or a pitch run. The cycle publishes its progress in atomics after
// every step; the front end's thread reads only those until the stepper is detached (LivePlant::run), then the
// scan itself.
class Stepper {
 public:
  virtual ~Stepper() = default;
  virtual double step(double t_s, double x_m, double v_mps, double f_n) noexcept = 0;  // RT-safe
  virtual void abort(const char* reason) noexcept = 0;                                 // RT-safe
  std::atomic<bool> finished{false};
  std::atomic<double> fraction{0.0}, elapsed_s{0.0}, remaining_s{std::nan("")};
  std::atomic<int> position{0};
  std::atomic<std::size_t> count{0};  // breakaways final below this index
};
template <typename Scan>
class StepperOf final : public Stepper {
 public:
  explicit StepperOf(Scan& scan) : scan_(scan) {}
  // RT-safe.
  double step(double t, double x, double v, double f) noexcept override {
    const double u = scan_.step(t, x, v, f);
    publish();
    return u;
  }
  // RT-safe.
  void abort(const char* reason) noexcept override {
    scan_.abort(reason);
    publish();
  }

 private:
  // RT-safe.
  void publish() noexcept {
    fraction.store(scan_.progress(), std::memory_order_relaxed);
    if constexpr (std::is_same_v<Scan, calibrate::BreakawayScan>) {
      elapsed_s.store(scan_.elapsed_s(), std::memory_order_relaxed);
      remaining_s.store(scan_.remaining_s(), std::memory_order_relaxed);
      position.store(scan_.current_position(), std::memory_order_relaxed);
      count.store(scan_.count(), std::memory_order_release);
    }
    finished.store(scan_.finished(), std::memory_order_release);
  }
  Scan& scan_;
};

// The plant over DDS, as a controller sees it: MachineState in, MachineCommand out. The scan drives one axis; the
// command holds every axis of the machine, the others at zero force and disabled.
class LivePlant : public fdds::DataReaderListener {
 public:
  LivePlant(const Params& params, const Options& o)
      : axis_(static_cast<unsigned>(o.axis)),
        machine_(static_cast<std::uint32_t>(params.run.machine)),
        rt_{params.rt.controller_priority, params.rt.controller_cpu, true, true, params.rt.memory_lock == "all"},
        outcome_(apply_realtime(rt_)),
        participant_(params.run.domain_id, o.qos.empty() ? tribo::dds::default_qos_file() : o.qos, "tribo-calibrate",
                     tribo::dds::Security{o.secure_dir, "calibrate", ""}) {
    make_thread_normal();  // this thread prints and writes files
    writer_ = participant_.writer(tribo::dds::kMachineCommandTopic, tribo::dds::kCommandWriterProfile);
    // Below every controller's (50 standby, 100 active): a running controller keeps the plant, and the scan,
    // seeing another writer's commands applied, refuses to go on.
    fdds::DataWriterQos qos;
    writer_->get_qos(qos);
    qos.ownership_strength().value = kCalibrateStrength;
    if (writer_->set_qos(qos) != ReturnCode_t::RETCODE_OK) {
      throw std::runtime_error("cannot set the command writer's ownership strength: check the QoS file");
    }
    own_id_ = tribo::dds::writer_id(writer_->get_instance_handle());
    profiles_ = participant_.writer(tribo::dds::kFrictionProfileTopic, tribo::dds::kLatchedWriterProfile);
    command_.machine(static_cast<std::uint32_t>(params.run.machine));
    command_.axes().reserve(TRIBO_MAX_AXES);  // sized to the plant's axes in the cycle, without allocating
    state_.axes().reserve(TRIBO_MAX_AXES);
    writer_->register_instance(&command_);
    participant_.reader(tribo::dds::kFrictionProfileTopic, tribo::dds::kLatchedReaderProfile, &truth_listener_);
    participant_.reader(tribo::dds::kMachineStateTopic, tribo::dds::kCyclicReaderProfile, this);
    promote_threads(rt_, outcome_);
    tribo::dds::log_realtime_outcome(outcome_, rt_);
  }
  ~LivePlant() override { demote_threads(); }

  // Non-RT: waits for the axis's first state; returns its position.
  double wait_for_plant(double timeout_s) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < end && !stop_requested()) {
      if (samples_.load() > 0) return first_x_.load();
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    if (axes_seen_.load() != 0) {
      throw std::runtime_error("the plant has " + std::to_string(axes_seen_.load()) + " axes: there is no axis " +
                               std::to_string(axis_) + " to calibrate (--axis)");
    }
    throw std::runtime_error("no plant state for machine " + std::to_string(machine_) +
                             " on this domain: start tribo-plant-sim or tribo-drive-bridge (same run.domain_id and "
                             "run.machine)");
  }

  // Non-RT: runs the stepper until it finishes, calling tick() about every 100 ms. Ctrl-C and a silent plant
  // stop it at zero force. Returns the failure reason the front end saw (empty: the stepper's own outcome).
  template <typename Tick>
  std::string run(Stepper& stepper, Tick tick) {
    started_samples_.store(samples_.load());
    stepper_.store(&stepper);
    std::string reason;
    while (!stepper.finished.load()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      tick();
      const char* why = nullptr;
      if (stop_requested()) why = "stopped by the operator (Ctrl-C)";
      if (tribo::now_ns() - last_arrival_ns_.load() > 100'000'000) why = "the plant went silent for 100 ms";
      if (why != nullptr) {
        abort_request_.store(why);
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
        if (!stepper.finished.load()) reason = why;  // the cycle did not run to take it: detach below
        break;
      }
    }
    stepper_.store(nullptr);
    while (in_step_.load()) std::this_thread::yield();
    // Zero force, disabled, a few times (best effort topic).
    for (auto& a : command_.axes()) a = msg::AxisCommand{};
    for (int i = 0; i < 20 && !command_.axes().empty(); ++i) {
      command_.seq(++seq_);
      writer_->write(&command_);
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    tick();
    return reason;
  }

  // RT: the Fast DDS receive thread. RT-safe: no allocation, no locks; the stepper's step() is the cycle.
  void on_data_available(fdds::DataReader* reader) override {
    while (reader->take_next_sample(&state_, &info_) == ReturnCode_t::RETCODE_OK) {
      if (!info_.valid_data || state_.machine() != machine_) continue;
      axes_seen_.store(static_cast<std::uint32_t>(state_.axes().size()));
      if (axis_ >= state_.axes().size()) continue;
      const msg::AxisState& x = state_.axes()[axis_];
      last_arrival_ns_.store(tribo::now_ns());
      if (samples_.fetch_add(1) == 0) first_x_.store(x.position_m());
      in_step_.store(true);
      Stepper* s = stepper_.load();
      if (s != nullptr && !s->finished.load(std::memory_order_relaxed)) {
        if (const char* why = abort_request_.load()) s->abort(why);
        const std::uint64_t n = samples_.load() - started_samples_.load();
        if ((x.fault_flags() & msg::PLANT_FAULT_LATCHED) != 0) {
          s->abort("the plant is latched at zero force: clear it with `tribo enable plant`");
        } else if (n > 300 && x.command_source() != own_id_) {
          s->abort("another writer owns the plant's commands (a controller?): stop it before calibrating");
        }
        const double u = s->step(static_cast<double>(state_.sample_time_ns()) * 1e-9, x.position_m(),
                                 x.velocity_mps(), x.applied_force_n());
        command_.axes().resize(state_.axes().size());  // within the reserved capacity
        command_.seq(++seq_);
        command_.answers_seq(state_.seq());
        command_.state_sample_time_ns(state_.sample_time_ns());
        command_.axes()[axis_].force_n(u);
        command_.axes()[axis_].enable(!s->finished.load(std::memory_order_relaxed));
        writer_->write(&command_);
      }
      in_step_.store(false);
    }
  }

  // Non-RT: the plant's true profile of this axis and its c, if a simulator published them.
  std::optional<std::pair<ProfileSet, double>> truth() {
    std::lock_guard<std::mutex> lock(truth_listener_.mutex);
    return truth_listener_.truth;
  }
  void publish_measured(const ProfileSet& p) {
    msg::FrictionProfile m = tribo::dds::to_msg(p, axis_, msg::PROFILE_MEASURED, std::nan(""));
    profiles_->write(&m);
  }

 private:
  struct TruthListener : fdds::DataReaderListener {
    explicit TruthListener(unsigned axis) : axis(axis) {}
    void on_data_available(fdds::DataReader* reader) override {
      msg::FrictionProfile p;
      fdds::SampleInfo info;
      while (reader->take_next_sample(&p, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data || p.axis() != axis || p.role() != msg::PROFILE_TRUE) continue;
        try {
          auto set = tribo::dds::from_msg(p);
          std::lock_guard<std::mutex> lock(mutex);
          truth = std::make_pair(std::move(set), p.scale_c());
        } catch (const std::exception& e) {
          spdlog::warn("ignored a friction profile message: {}", e.what());
        }
      }
    }
    unsigned axis;
    std::mutex mutex;
    std::optional<std::pair<ProfileSet, double>> truth;
  };

  unsigned axis_;
  std::uint32_t machine_;
  RtRequest rt_;
  RtOutcome outcome_;
  TruthListener truth_listener_{axis_};
  fdds::DataWriter* writer_ = nullptr;
  fdds::DataWriter* profiles_ = nullptr;
  std::uint64_t own_id_ = 0;
  msg::MachineState state_;
  fdds::SampleInfo info_;
  msg::MachineCommand command_;
  std::atomic<std::uint32_t> axes_seen_{0};  // the plant's axes, from its newest state
  std::uint64_t seq_ = 0;
  std::atomic<Stepper*> stepper_{nullptr};
  std::atomic<bool> in_step_{false};
  std::atomic<const char*> abort_request_{nullptr};
  std::atomic<std::uint64_t> samples_{0}, started_samples_{0};
  std::atomic<double> first_x_{0.0};
  std::atomic<std::int64_t> last_arrival_ns_{0};
  // Last: destroyed first, so its readers stop calling this object and truth_listener_ before any member goes.
  tribo::dds::Participant participant_;
};

void progress_bar(double fraction, const std::string& what) {
  static int last_decile = -1;
  const int width = 30;
  const int filled = static_cast<int>(std::lround(fraction * width));
  if (isatty(STDERR_FILENO)) {
    std::fprintf(stderr, "\r[%s%s] %3.0f %% %s   ", std::string(static_cast<std::size_t>(filled), '#').c_str(),
                 std::string(static_cast<std::size_t>(width - filled), '.').c_str(), 100.0 * fraction, what.c_str());
    std::fflush(stderr);
  } else if (static_cast<int>(fraction * 10) != last_decile) {
    last_decile = static_cast<int>(fraction * 10);
    std::fprintf(stderr, "%3.0f %% %s\n", 100.0 * fraction, what.c_str());
  }
}

std::string fmt_s(double s) {
  if (!std::isfinite(s)) return "?";
  char b[32];
  std::snprintf(b, sizeof b, "%.0f s", s);
  return b;
}

calibrate::BreakawayConfig breakaway_config(const Params& p, const Options& o, double start_m) {
  calibrate::BreakawayConfig c;
  c.start_m = start_m;
  c.period_m = o.period_m > 0.0 ? o.period_m : p.drive.pitch_m;
  c.positions = o.positions;
  c.repeats = o.repeats;
  c.ramp_n_per_s = o.ramp_n_per_s;
  c.force_limit_n = o.force_limit_n > 0.0 ? o.force_limit_n : p.controller.force_limit_n;
  c.motion_threshold_m = o.motion_threshold_m;
  c.creep_speed_mps = o.creep_speed_mps;
  c.move_timeout_s = o.move_timeout_s;
  c.kv_n_s_per_m = 100.0 * p.controller.mass_kg;
  c.travel_min_m = o.travel_min_m > -1e299 ? o.travel_min_m : p.plant.travel_min_m;
  c.travel_max_m = o.travel_max_m < 1e299 ? o.travel_max_m : p.plant.travel_max_m;
  return c;
}

void write_breakaway_rows(std::ofstream& csv, const calibrate::BreakawayScan& scan, std::size_t& written,
                          std::size_t upto) {
  for (; written < upto; ++written) {
    const calibrate::Breakaway& b = scan.measurements()[written];
    csv << b.position << ',' << b.direction << ',' << b.repeat << ',' << b.x_m << ',' << b.force_n << ',' << b.t_s
        << '\n';
  }
  csv.flush();
}

std::string profile_plot(bool with_truth) {
  std::ostringstream gp;
  gp << "set terminal pngcairo size 1000,700\nset output 'calibration.png'\nset datafile separator ','\n"
        "set multiplot layout 2,1 title 'Breakaway friction against position (paper, Figure 4)'\n"
        "set grid\nset ylabel 'N'\n";
  for (int d = 0; d < 2; ++d) {
    const char* name = d == 0 ? "forward (+x)" : "backward (-x)";
    const int col = d == 0 ? 2 : 3;
    if (d == 1) gp << "set xlabel 'position, mm'\n";
    gp << "plot 'breakaway.csv' skip 1 using ($2 " << (d == 0 ? ">" : "<") << " 0 ? $4*1e3 : NaN):(abs($5)) "
       << "with points pt 7 ps 0.5 title '" << name << ": each ramp'";
    gp << ", 'profile.csv' using ($1*1e3):" << col << " with steps lw 2 title 'measured profile'";
    if (with_truth) gp << ", 'profile_true_breakaway.csv' using ($1*1e3):" << col << " with lines title 'true'";
    gp << "\n";
  }
  gp << "unset multiplot\n";
  return gp.str();
}

}  // namespace

int run_breakaway(const Options& o) {
  const Params params = load(o);
  fs::create_directories(o.out_dir);
  std::ofstream csv(fs::path(o.out_dir) / "breakaway.csv");
  csv << "position,direction,repeat,x_m,force_n,t_s\n";
  csv.precision(9);
  std::size_t written = 0;
  std::optional<std::pair<ProfileSet, double>> truth;
  std::string front_failure;
  std::optional<calibrate::BreakawayScan> scan;
  const auto wall0 = std::chrono::steady_clock::now();
  double table_s = 0.0;
  std::optional<LivePlant> live;
  if (o.offline) {
    const ProfileSet true_profile = plant_profile(params.plant, static_cast<unsigned>(o.axis));
    truth = std::make_pair(true_profile, params.plant.c * params.plant.static_ratio);
    const double start = o.start_m > -1e299 ? o.start_m : params.plant.initial_position_m;
    scan.emplace(breakaway_config(params, o, start));
    plant::PlantEmulator emu(plant::emulator_config_from(params, static_cast<unsigned>(o.axis)), true_profile,
                             params.plant.initial_position_m, 0);
    table_s = calibrate::run_offline(*scan, emu, params.rt.period_s, 100e-6, 1e5);
    write_breakaway_rows(csv, *scan, written, scan->count());
  } else {
    install_stop_handlers();
    live.emplace(params, o);
    const double x0 = live->wait_for_plant(5.0);
    scan.emplace(breakaway_config(params, o, o.start_m > -1e299 ? o.start_m : x0));
    spdlog::info("breakaway scan: {} positions over {} mm from {} mm, {} ramps each way; Ctrl-C stops at zero force",
                 o.positions, scan->config().period_m * 1e3, scan->config().start_m * 1e3, o.repeats);
    StepperOf<calibrate::BreakawayScan> stepper(*scan);
    front_failure = live->run(stepper, [&] {
      write_breakaway_rows(csv, *scan, written, stepper.count.load(std::memory_order_acquire));
      progress_bar(stepper.fraction.load(), "position " + std::to_string(stepper.position.load() + 1) + "/" +
                                                std::to_string(o.positions) + ", " + fmt_s(stepper.elapsed_s.load()) +
                                                " of table time, about " + fmt_s(stepper.remaining_s.load()) +
                                                " to go");
    });
    write_breakaway_rows(csv, *scan, written, scan->count());  // detached: the scan is ours now
    if (isatty(STDERR_FILENO)) std::fprintf(stderr, "\n");
    table_s = scan->elapsed_s();
    std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the plant's true profile, if any
    truth = live->truth();
    if (truth) truth->second *= params.plant.static_ratio;  // breakaway = static_ratio c f_s (same config assumed)
  }
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  json summary{{"kind", "breakaway"},
               {"mode", o.offline ? "offline" : "live"},
               {"positions", o.positions},
               {"repeats", o.repeats},
               {"period_m", scan->config().period_m},
               {"start_m", scan->config().start_m},
               {"ramp_n_per_s", o.ramp_n_per_s},
               {"breakaways", scan->count()},
               {"table_time_s", table_s},
               {"wall_time_s", wall_s}};
  const std::string failure = !front_failure.empty() ? front_failure : (scan->failed() ? scan->failure() : "");
  int rc = 0;
  if (!failure.empty()) {
    summary["failure"] = failure;
    spdlog::error("breakaway scan stopped at zero force at position {}/{}: {}; the {} breakaways measured are in {}",
                  scan->current_position() + 1, o.positions, failure, scan->count(),
                  (fs::path(o.out_dir) / "breakaway.csv").string());
    rc = 2;
  } else {
    const ProfileSet measured = scan->profile();
    {
      std::ofstream out(fs::path(o.out_dir) / "profile.csv");
      out << "# measured by tribo calibrate breakaway: " << o.positions << " positions, " << o.repeats
          << " ramps each way, mean breakaway per segment\n";
      write_profile_csv(out, measured);
    }
    // Spread over the repeats: the largest standard deviation at one position, per direction.
    double worst_sd[2] = {0.0, 0.0};
    for (int pos = 0; pos < o.positions; ++pos) {
      for (int d = 0; d < 2; ++d) {
        double s = 0, s2 = 0;
        int n = 0;
        for (std::size_t i = 0; i < scan->count(); ++i) {
          const auto& b = scan->measurements()[i];
          if (b.position != pos || (b.direction > 0) != (d == 1)) continue;
          s += std::fabs(b.force_n);
          s2 += b.force_n * b.force_n;
          ++n;
        }
        if (n > 1) worst_sd[d] = std::max(worst_sd[d], std::sqrt(std::max(0.0, (s2 - s * s / n) / (n - 1))));
      }
    }
    summary["spread_worst_sd_n"] = {{"forward", worst_sd[1]}, {"backward", worst_sd[0]}};
    const double worst_rel = std::max(worst_sd[1] / measured.forward.mean_n(), worst_sd[0] / measured.backward.mean_n());
    if (worst_rel > 0.05) {
      spdlog::warn("the repeats at one position spread by up to {:.1f} % (standard deviation): a noisy measurement; "
                   "more --repeats or a slower --ramp", 100 * worst_rel);
      summary["warnings"].push_back("repeats spread by up to " + std::to_string(100 * worst_rel) + " %");
    }
    summary["profile_mean_n"] = {{"forward", measured.forward.mean_n()}, {"backward", measured.backward.mean_n()}};
    if (truth) {
      const calibrate::ProfileError e = calibrate::compare_profiles(measured, truth->first, truth->second);
      summary["rms_error_vs_true"] = {{"forward", e.forward_rms_rel}, {"backward", e.backward_rms_rel}};
      // The true breakaway profile, sampled finely over the scanned period, for the plot.
      std::ofstream t(fs::path(o.out_dir) / "profile_true_breakaway.csv");
      t << "x_m,forward_n,backward_n\n";
      for (int j = 0; j < 1000; ++j) {
        const double x = measured.forward.origin_m() + (j + 0.5) * measured.forward.period_m() / 1000;
        t << x << ',' << truth->second * truth->first.forward.at(x) << ',' << truth->second * truth->first.backward.at(x)
          << '\n';
      }
      std::printf("measured profile against the true one: RMS error %.2f %% forward, %.2f %% backward\n",
                  100 * e.forward_rms_rel, 100 * e.backward_rms_rel);
    }
    if (live && o.publish) live->publish_measured(measured);
    std::printf("breakaway scan: %d positions x %d repeats in %.1f s of table time (%.1f s wall); profile: %s\n",
                o.positions, o.repeats, table_s, wall_s, (fs::path(o.out_dir) / "profile.csv").string().c_str());
    if (tribo::monitor::have_gnuplot()) {
      json warnings = json::array();
      tribo::monitor::run_gnuplot(o.out_dir, "calibration.gp", profile_plot(truth.has_value()), warnings);
      for (const auto& w : warnings) summary["warnings"].push_back(w);
    }
  }
  std::ofstream(fs::path(o.out_dir) / "calibration.json") << summary.dump(2) << "\n";
  return rc;
}

int run_pitch(const Options& o) {
  const Params params = load(o);
  fs::create_directories(o.out_dir);
  const double pitch_cfg = o.period_m > 0.0 ? o.period_m : params.drive.pitch_m;
  const double lo = o.travel_min_m > -1e299 ? o.travel_min_m : params.plant.travel_min_m;
  const double hi = o.travel_max_m < 1e299 ? o.travel_max_m : params.plant.travel_max_m;
  std::ofstream csv(fs::path(o.out_dir) / "pitch_runs.csv");
  csv << "run,direction,t_s,x_m,v_mps,force_n\n";
  csv.precision(9);
  std::optional<LivePlant> live;
  double x_now = o.start_m > -1e299 ? o.start_m : params.plant.initial_position_m;
  std::optional<plant::PlantEmulator> emu;
  if (o.offline) {
    emu.emplace(plant::emulator_config_from(params, static_cast<unsigned>(o.axis)),
                plant_profile(params.plant, static_cast<unsigned>(o.axis)), x_now, 0);
  } else {
    install_stop_handlers();
    live.emplace(params, o);
    x_now = live->wait_for_plant(5.0);
  }
  json summary{{"kind", "pitch"}, {"mode", o.offline ? "offline" : "live"}, {"configured_pitch_m", pitch_cfg}};
  json runs = json::array();
  std::vector<calibrate::PitchEstimate> estimates;
  int rc = 0;
  int run_index = 0;
  std::size_t recorded = 0;
  for (int dir : {1, -1}) {
    calibrate::PitchRunConfig c;
    c.direction = dir;
    c.distance_m = o.distance_m;
    c.drive_n = o.drive_n;
    c.damping_n_s_per_m = o.damping_n_s_per_m;
    c.target_speed_mps = o.target_speed_mps;
    c.force_limit_n = o.force_limit_n > 0.0 ? o.force_limit_n : params.controller.force_limit_n;
    c.motion_threshold_m = o.motion_threshold_m;
    c.travel_min_m = lo;
    c.travel_max_m = hi;
    calibrate::PitchRun run(c);
    std::string failure;
    if (o.offline) {
      // Offline the emulator runs on from where the last run stopped.
      calibrate::run_offline(run, *emu, params.rt.period_s, 100e-6, c.timeout_s + 1.0);
    } else {
      StepperOf<calibrate::PitchRun> stepper(run);
      failure = live->run(stepper, [&] {
        progress_bar((run_index + stepper.fraction.load()) / 2.0, dir > 0 ? "forward run" : "backward run");
      });
    }
    if (failure.empty() && run.failed()) failure = run.failure();
    for (const auto& s : run.samples()) {
      csv << run_index << ',' << dir << ',' << s.t_s << ',' << s.x_m << ',' << s.v_mps << ',' << s.force_n << '\n';
    }
    csv.flush();
    recorded += run.samples().size();
    json r{{"direction", dir}, {"breakaway_n", run.breakaway_n()}, {"drive_n", run.drive_n()},
           {"damping_n_s_per_m", run.damping()}, {"samples", run.samples().size()}};
    if (!failure.empty()) {
      r["failure"] = failure;
      spdlog::error("{} pitch run stopped at zero force: {}", dir > 0 ? "forward" : "backward", failure);
      rc = 2;
    } else {
      try {
        const calibrate::PitchEstimate e = calibrate::estimate_pitch(run.samples(), pitch_cfg / 1000.0, pitch_cfg,
                                                                     1.5 * pitch_cfg);
        r["pitch_m"] = e.period_m;
        r["stderr_m"] = e.stderr_m;
        r["peak_correlation"] = e.peak_correlation;
        r["peaks"] = e.peaks;
        r["length_m"] = e.length_m;
        estimates.push_back(e);
        std::printf("%s run: period %.4f mm +- %.4f mm (autocorrelation peak %.2f, %d peaks over %.1f mm)\n",
                    dir > 0 ? "forward" : "backward", e.period_m * 1e3, e.stderr_m * 1e3, e.peak_correlation, e.peaks,
                    e.length_m * 1e3);
      } catch (const std::invalid_argument& e) {
        r["failure"] = e.what();
        spdlog::error("{} pitch run: {}", dir > 0 ? "forward" : "backward", e.what());
        rc = 2;
      }
    }
    runs.push_back(r);
    ++run_index;
    if (rc != 0) break;
  }
  if (isatty(STDERR_FILENO) && !o.offline) std::fprintf(stderr, "\n");
  summary["runs"] = runs;
  if (!estimates.empty()) {
    double s = 0.0;
    for (const auto& e : estimates) s += e.period_m;
    const double pitch = s / static_cast<double>(estimates.size());
    double spread = 0.0;
    for (const auto& e : estimates) spread = std::max(spread, std::fabs(e.period_m - pitch));
    summary["pitch_m"] = pitch;
    summary["difference_from_configured"] = pitch / pitch_cfg - 1.0;
    std::printf("pitch %.4f mm (directions within %.4f mm); configured %.4f mm: %+.2f %%\n", pitch * 1e3,
                spread * 1e3, pitch_cfg * 1e3, 100.0 * (pitch / pitch_cfg - 1.0));
  }
  if (recorded > 0 && tribo::monitor::have_gnuplot()) {
    std::ostringstream gp;
    gp << "set datafile separator ','\nset grid\nset terminal pngcairo size 1000,500\n"
          "set output 'fig2_velocity_time.png'\nset title 'Velocity at constant voltage against time (paper, Figure 2)'\n"
          "set xlabel 's'\nset ylabel 'mm/s'\n"
          "plot 'pitch_runs.csv' skip 1 using ($2 > 0 ? $3 : NaN):($5*1e3) with lines title 'forward', "
          "'' skip 1 using ($2 < 0 ? $3 : NaN):($5*1e3) with lines title 'backward'\n"
          "set output 'fig3_velocity_position.png'\n"
          "set title 'Velocity against position (paper, Figure 3): the pattern repeats with the screw pitch'\n"
          "set xlabel 'position, mm'\n"
          "plot 'pitch_runs.csv' skip 1 using ($2 > 0 ? $4*1e3 : NaN):($5*1e3) with lines title 'forward', "
          "'' skip 1 using ($2 < 0 ? $4*1e3 : NaN):(-$5*1e3) with lines title 'backward (speed)'\n";
    json warnings = json::array();
    tribo::monitor::run_gnuplot(o.out_dir, "pitch.gp", gp.str(), warnings);
    if (!warnings.empty()) summary["warnings"] = warnings;
  }
  std::ofstream(fs::path(o.out_dir) / "pitch.json") << summary.dump(2) << "\n";
  return rc;
}

}  // namespace tribo::calibrate_tool
