// tribo: the front door. `tribo up` starts the monitor, the controller and the plant emulator on this host with
// their real-time settings and stops them cleanly (up.cpp); `tribo report` rebuilds a run's report; `tribo params`
// prints every parameter with its default, unit and range; `tribo enable|disable plant|controller` and
// `tribo configure` act on running processes (requests.cpp); `tribo bench` measures (bench.cpp); `tribo calibrate`
// measures the table (calibrate.cpp); `tribo chaos --stall` makes a quiet host a busy one (chaos.cpp). This file is
// the command line.
#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "tools/bench.hpp"
#include "tools/calibrate.hpp"
#include "tools/chaos.hpp"
#include "tools/commands.hpp"
#include "tools/soak.hpp"
#include "tools/tune.hpp"
#include "tribo/params/params.hpp"
#include "tribo/common/signals.hpp"
#include "tribo/dds/security.hpp"
#include "tribo/monitor/report.hpp"

int main(int argc, char** argv) {
  tribo::install_stop_handlers();  // first: a stop during the set-up is kept (common/signals.hpp)
  CLI::App app{"tribo: position-dependent friction compensation for ballscrew tables, over DDS"};
  app.require_subcommand(1);

  tribo::commands::UpOptions up;
  bool no_monitor = false;
  auto* up_cmd = app.add_subcommand("up", "start monitor, controller and plant-sim on this host; Ctrl-C stops all");
  up_cmd->add_option("--config", up.configs, "YAML parameter file; repeatable, later files override earlier ones")
      ->check(CLI::ExistingFile);
  up_cmd->add_option("--set", up.sets, "override one parameter: section.key=value (repeatable)");
  up_cmd->add_option_function<double>("--duration", [&up](double s) { up.duration_s = s; },
                                      "run this many seconds, then stop (default: run.duration_s; 0: forever)")
      ->check(CLI::Validator(
          [](const std::string& text) {
            double s = 0.0;
            if (!CLI::detail::lexical_cast(text, s) || !(s >= 0.0) || !std::isfinite(s)) {
              return "'" + text + "' is not a duration: give seconds >= 0 (0: until Ctrl-C)";
            }
            return std::string();
          },
          "SECONDS >= 0"));
  up_cmd->add_option("--out", up.out, "run directory (default: run.out_dir)");
  up_cmd->add_flag("--no-monitor", no_monitor, "start controller and plant only");
  up_cmd->add_option("--machines", up.machines, "start N machines (run.machine, +1, ...), each with its own plant "
                     "and controller, recorded by one monitor in RUN_DIR/machine-M (default 1)")
      ->check(CLI::Range(1, 64));
  up_cmd->add_flag("--standby", up.standby, "also start a hot standby controller (controller.role=standby)");
  up_cmd->add_option("--plant", up.plant, "sim (tribo-plant-sim), bridge (tribo-drive-bridge to the drive in drive.*), "
                     "virtual-drive (the bridge and tribo-virtual-drive)")
      ->check(CLI::IsMember({"sim", "bridge", "virtual-drive"}));
  up_cmd->add_option("--qos", up.qos, "Fast DDS QoS file for all three (default: qos.xml in tribo's share directory)")->check(CLI::ExistingFile);
  up_cmd->add_option("--secure", up.secure_dir, "DDS-Security for every process: the key directory of `tribo keys init`");
  up_cmd->add_flag("--raw-topics", up.raw_topics, "the monitor also logs MachineState and MachineCommand (costs latency)");
  up_cmd->add_flag("--lockstep", up.lockstep, "plant.clock=lockstep: a tick as soon as its command came, as fast as the "
                   "loop goes; --duration is the plant's time, and the run ends when the plant has run it");
  up_cmd->add_flag("--realtime-pace", up.realtime_pace, "with --lockstep: no faster than one tick per period");

  std::string report_dir;
  auto* report_cmd = app.add_subcommand("report", "rebuild summary.json and plots of a run directory");
  report_cmd->add_option("dir", report_dir, "run directory holding record.csv")->required()->check(CLI::ExistingDirectory);

  auto* params_cmd = app.add_subcommand("params", "print every parameter: key, default, unit, range, meaning");

  constexpr const char* kMachineHelp =
      "the machine (its run.machine), or all: every machine on the domain (default: the domain's one machine; with "
      "several it asks which)";
  tribo::commands::RequestOptions req;
  auto* enable_cmd = app.add_subcommand(
      "enable", "clear a latched fault: the plant accepts commands again / the controller takes the plant writing now");
  auto* disable_cmd = app.add_subcommand("disable", "zero force now, latched until `tribo enable`");
  for (auto* c : {enable_cmd, disable_cmd}) {
    c->add_option("target", req.target, "plant or controller")->check(CLI::IsMember({"plant", "controller"}));
    c->add_option("--axis", req.axis, "one axis (default: all)");
    c->add_option("--machine", req.machine.text, kMachineHelp);
    c->add_option("--timeout", req.timeout_s, "seconds to wait for the controller's answer (default 3)");
    c->add_option("--set", req.sets, "parameter override, e.g. run.domain_id=3 (repeatable)");
    c->add_option("--qos", req.qos, "Fast DDS QoS file (default: qos.xml in tribo's share directory)");
    c->add_option("--secure", req.secure_dir, "DDS-Security: the key directory (runs as role 'operator')");
  }

  tribo::commands::ConfigureOptions configure_opts;
  auto* configure_cmd = app.add_subcommand(
      "configure", "switch a running controller's scheme and gains (at a cycle boundary, bumpless)");
  configure_cmd->add_option("--axis", configure_opts.axis, "one axis (default: all)");
  configure_cmd->add_option("--machine", configure_opts.machine.text, kMachineHelp);
  configure_cmd->add_option("--scheme", configure_opts.scheme, "none | constant | position | asymmetric");
  configure_cmd->add_option("--kp", configure_opts.kp, "PD position gain, N/m");
  configure_cmd->add_option("--kd", configure_opts.kd, "PD velocity gain, N s/m");
  configure_cmd->add_option("--k", configure_opts.k, "observer gain k of eq. (7)");
  configure_cmd->add_option("--mu", configure_opts.mu, "observer exponent mu of eq. (7)");
  configure_cmd->add_option("--set", configure_opts.sets, "parameter override, e.g. run.domain_id=3 (repeatable)");
  configure_cmd->add_option("--qos", configure_opts.qos, "Fast DDS QoS file (default: qos.xml in tribo's share directory)");
  configure_cmd->add_option("--timeout", configure_opts.timeout_s, "seconds to wait for the new revision (default 3)");
  configure_cmd->add_option("--secure", configure_opts.secure_dir, "DDS-Security: the key directory (runs as role 'operator')");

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
  latency_cmd->add_flag("--live-client", bench.live_client,
                        "also run tribo with a live-view client subscribed to every channel: its cost and losses");
  latency_cmd->add_option("--live-rounds", bench.live_rounds,
                          "--live-client: alternating rounds without and with the client; the verdict takes the "
                          "median (default 1)")
      ->check(CLI::Range(1, 20));
  latency_cmd->add_option("--secure", bench.secure_dirs,
                          "also run tribo with DDS-Security from this key directory (tribo keys init), side by side "
                          "(repeatable: one run per directory, in the order given)");
  // The benches that run tribo once per axis count.
  auto per_axis_count = [&bench, bench_cmd](const char* name, const char* what, std::vector<int>& counts,
                                            const char* counts_default, const char* duration_what) {
    auto* cmd = bench_cmd->add_subcommand(name, what);
    cmd->add_option("--axes", counts, std::string("axis counts to run (default ") + counts_default + ")")
        ->delimiter(',');
    cmd->add_option("--duration", bench.duration_s, std::string(duration_what) + " per run (default 30)");
    cmd->add_option("--out", bench.out_dir, "output directory (default runs/bench)");
    cmd->add_option("--qos", bench.qos_file, "QoS file (default: qos.xml in tribo's share directory)");
    cmd->add_option("--set", bench.sets, "parameter override for tribo (repeatable)");
    return cmd;
  };
  std::vector<int> bench_axes{1, 2, 8, 32, 64};
  auto* axes_cmd = per_axis_count("axes", "the live system with N axes in one controller, for each N", bench_axes,
                                  "1 2 8 32 64", "seconds");
  std::vector<int> lockstep_axes{1, 64};
  auto* lockstep_cmd = per_axis_count("lockstep", "the loop in lockstep: plant ticks per second of wall time",
                                      lockstep_axes, "1 64", "plant seconds");

  std::vector<int> fleet_machines{1, 2, 4};
  int fleet_axes = 16;
  auto* fleet_cmd = bench_cmd->add_subcommand(
      "fleet", "N machines on this host, each its own plant and controller, one monitor for all, against one machine alone");
  fleet_cmd->add_option("--machines", fleet_machines, "machine counts to run (default 1 2 4)")
      ->delimiter(',')
      ->check(CLI::Range(1, 64));
  fleet_cmd->add_option("--axes", fleet_axes, "axes of each machine (default 16)")->check(CLI::Range(1, 64));
  fleet_cmd->add_option("--duration", bench.duration_s, "seconds per run (default 30)");
  fleet_cmd->add_option("--out", bench.out_dir, "output directory (default runs/bench)");
  fleet_cmd->add_option("--qos", bench.qos_file, "QoS file (default: qos.xml in tribo's share directory)");
  fleet_cmd->add_option("--set", bench.sets, "parameter override for tribo (repeatable)");

  tribo::calibrate_tool::Options cal;
  auto* calibrate_cmd = app.add_subcommand("calibrate", "measure the friction profile and the screw pitch (paper, section 2)");
  calibrate_cmd->require_subcommand(1);
  auto* breakaway_cmd = calibrate_cmd->add_subcommand(
      "breakaway", "breakaway force at N positions over one pitch, each way, repeated: writes profile.csv");
  auto* pitch_cmd = calibrate_cmd->add_subcommand(
      "pitch", "constant-voltage runs each way; the period of the velocity ripple against position");
  auto* speed_cmd = calibrate_cmd->add_subcommand(
      "speed", "constant-speed runs each way over one window: the friction map's speed curve, writes friction.yaml");
  auto* identify_cmd = calibrate_cmd->add_subcommand(
      "identify", "a multisine on the PD along a constant-speed run: the axis's frequency response, its mass, mode "
                  "and delay fitted (identify.json, for tribo tune --model)");
  for (auto* c : {breakaway_cmd, pitch_cmd, speed_cmd, identify_cmd}) {
    c->add_option("--config", cal.config_files, "YAML parameter file (the plant's or the bridge's; repeatable: a scenario, "
                  "then overlays)")->check(CLI::ExistingFile);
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
  breakaway_cmd->add_option("--steps", cal.step_hold_s,
                            "a staircase instead of the ramp, each step held this long, s (0.05 for a contact with "
                            "presliding: the breakaway is the first step the table does not come to rest after, and "
                            "the travel before it is the presliding travel; default 0: the ramp)")
      ->check(CLI::Range(0.0, 10.0));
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
  speed_cmd->add_option("--speed-min", cal.speed_min_mps, "slowest run, m/s (default 0.002)");
  speed_cmd->add_option("--speed-max", cal.speed_max_mps, "fastest run, m/s (default 0.8 x controller.max_speed_mps, "
                        "at most 0.3)");
  speed_cmd->add_option("--speeds", cal.speed_count, "runs each way, log-spaced (default 12)")
      ->check(CLI::Range(5, 200));
  speed_cmd->add_option("--window", cal.window_m, "length the mean force is taken over, m (default 0.02)");
  speed_cmd->add_option("--accel", cal.accel_mps2, "acceleration of the moves, m/s^2 (default 0.5)");
  speed_cmd->add_option("--bandwidth", cal.bandwidth_hz, "the sweep's position loop, Hz (default 16; 32 on the family's tables, docs/friction-map.md)");
  identify_cmd->add_option("--speed", cal.identify_speed_mps, "the run's constant speed, m/s (default 0.02)");
  identify_cmd->add_option("--periods", cal.identify_periods, "1 s periods of the excitation at speed, the first "
                           "left out (default 7)")->check(CLI::Range(3, 1000));
  identify_cmd->add_option("--excitation", cal.excitation_n, "the multisine's peak force, N (default 10 % of the "
                           "force limit)");
  identify_cmd->add_option("--lo", cal.lo_hz, "lowest line, Hz (default 10: below it friction's position ripple bends the response)");
  identify_cmd->add_option("--hi", cal.hi_hz, "highest line, Hz (default 0.45 / rt.period_s)");
  identify_cmd->add_option("--lines", cal.lines, "lines, log-spaced (default 80)")->check(CLI::Range(4, 500));
  identify_cmd->add_option("--accel", cal.accel_mps2, "acceleration of the ramps, m/s^2 (default 0.5)");

  tribo::tune_tool::Options tune;
  auto* tune_cmd = app.add_subcommand(
      "tune", "the position loop's PD gains for the axis of plant.*: the highest bandwidth that keeps the margins "
              "on its sampled loop, and what limited it; writes tuned.yaml");
  tune_cmd->add_option("--config", tune.configs, "YAML parameter file (repeatable: a scenario, then overlays)")
      ->check(CLI::ExistingFile);
  tune_cmd->add_option("--set", tune.sets, "parameter override (repeatable)");
  tune_cmd->add_option("--out", tune.out_dir, "output directory (default runs/tune)");
  tune_cmd->add_option("--delay-us", tune.delay_us, "sample to command applied, us (default: the model's, else 100: "
                       "about the live loop's p99 here; 0 for tribo-sim's lockstep)")
      ->check(CLI::Range(0.0, 999.0));
  tune_cmd->add_option("--model", tune.model, "identify.json of tribo calibrate identify: tune the axis it fitted "
                       "instead of plant.*")->check(CLI::ExistingFile);
  tune_cmd->add_option("--phase-margin", tune.phase_margin_deg, "degrees (default 45)")->check(CLI::Range(1.0, 89.0));
  tune_cmd->add_option("--gain-margin", tune.gain_margin_db, "dB (default 6)")->check(CLI::Range(0.5, 40.0));
  tune_cmd->add_option("--noise-share", tune.noise_share, "one encoder count may move the command by this share of "
                       "controller.force_limit_n (default 0.05)")
      ->check(CLI::Range(1e-4, 1.0));
  tune_cmd->add_flag("--no-notch", tune.no_notch, "on a two-mass axis, do not try a notch at its mode (PD alone)");
  tune_cmd->add_flag("--highest-bandwidth", tune.highest_bandwidth,
                     "on a two-mass axis, take the notch that allows the highest bandwidth, not the one whose loop "
                     "amplifies a force on the table least");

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

  tribo::chaos::StallOptions chaos;
  bool chaos_stall = false;
  auto* chaos_cmd = app.add_subcommand("chaos", "a busy host on a quiet one: stall tribo's real-time processes "
                                                "(SIGSTOP / SIGCONT) at random, until Ctrl-C or --duration");
  chaos_cmd->add_flag("--stall", chaos_stall, "stall the plant, controller, drive bridge and virtual drive processes")
      ->required();
  chaos_cmd->add_option("--duration", chaos.duration_s, "seconds to run (default 0: until Ctrl-C)");
  chaos_cmd->add_option("--min-ms", chaos.min_stall_ms, "shortest stall, ms (default 1)");
  chaos_cmd->add_option("--max-ms", chaos.max_stall_ms, "longest stall, ms (default 40)");
  chaos_cmd->add_option("--min-gap-ms", chaos.min_gap_ms, "shortest time between stalls, ms (default 50)");
  chaos_cmd->add_option("--max-gap-ms", chaos.max_gap_ms, "longest time between stalls, ms (default 500)");
  chaos_cmd->add_option("--seed", chaos.seed, "seed of the random stalls (default 1)");
  chaos_cmd->add_flag("--all", chaos.all_at_once, "stall every process found at once (default: one at a time)");

  tribo::soak::SoakOptions soak;
  auto* soak_cmd = app.add_subcommand("soak", "a chaos soak: monitor, controller, standby and plant, one fault every "
                                              "20-60 s (kill -9, SIGSTOP, restart), the operator's enables, a report");
  soak_cmd->add_option("--duration", soak.duration_s, "seconds to run (default 3600)");
  soak_cmd->add_option("--min-gap", soak.min_gap_s, "shortest time between faults, s (default 20)");
  soak_cmd->add_option("--max-gap", soak.max_gap_s, "longest time between faults, s (default 60)");
  soak_cmd->add_option("--seed", soak.seed, "seed of the faults (default 1)");
  soak_cmd->add_option("--out", soak.out_dir, "output directory (default runs/soak)");
  soak_cmd->add_option("--config", soak.configs, "YAML parameter file for every process (repeatable)")
      ->check(CLI::ExistingFile);
  soak_cmd->add_option("--set", soak.sets, "parameter override for every process (repeatable)");

  CLI11_PARSE(app, argc, argv);
  // Only up, calibrate and soak poll for a stop; every other command takes SIGINT and SIGTERM as a program does.
  if (!*up_cmd && !*breakaway_cmd && !*pitch_cmd && !*speed_cmd && !*identify_cmd && !*chaos_cmd && !*soak_cmd) {
    tribo::restore_default_stop_handlers();
  }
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
    if (*speed_cmd) return tribo::calibrate_tool::run_speed(cal);
    if (*identify_cmd) return tribo::calibrate_tool::run_identify(cal);
    if (*up_cmd) {
      up.monitor = !no_monitor;
      return tribo::commands::up(up);
    }
    if (*report_cmd) {
      const auto summary = tribo::monitor::write_report(report_dir);
      std::printf("%s", tribo::monitor::summary_table(summary).c_str());
      std::printf("report: %s/summary.json\n", report_dir.c_str());
      return 0;
    }
    if (*enable_cmd || *disable_cmd) {
      req.enable = enable_cmd->parsed();
      return tribo::commands::request(req);
    }
    if (*configure_cmd) return tribo::commands::configure(configure_opts);
    if (*tune_cmd) return tribo::tune_tool::run(tune);
    if (*soak_cmd) return tribo::soak::run_soak(soak);
    if (*chaos_cmd) {
      tribo::chaos::run_stalls(chaos);
      return 0;
    }
    if (*latency_cmd) return tribo::bench::run_latency_bench(bench);
    if (*axes_cmd) return tribo::bench::run_axes_bench(bench, bench_axes);
    if (*lockstep_cmd) return tribo::bench::run_lockstep_bench(bench, lockstep_axes);
    if (*fleet_cmd) return tribo::bench::run_fleet_bench(bench, fleet_machines, fleet_axes);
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
