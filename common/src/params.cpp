#include "tribo/common/params.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <functional>
#include <iomanip>
#include <limits>
#include <map>
#include <ostream>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <variant>

namespace tribo {
namespace {


struct ParamSpec {
  const char* key;
  const char* unit;
  double min;
  double max;
  const char* choices;  // for strings: allowed values, "" = free text
  const char* meaning;
  std::function<void*(Params&)> field;
  enum Kind { kDouble, kInt, kUint, kString } kind;
};

constexpr double kInf = std::numeric_limits<double>::infinity();

template <typename T>
void* addr(T& member) {
  return static_cast<void*>(&member);
}

#define TRIBO_D(key, sect, name, unit, lo, hi, meaning) \
  ParamSpec{key, unit, lo, hi, "", meaning, [](Params& p) { return addr(p.sect.name); }, ParamSpec::kDouble}
#define TRIBO_I(key, sect, name, unit, lo, hi, meaning) \
  ParamSpec{key, unit, lo, hi, "", meaning, [](Params& p) { return addr(p.sect.name); }, ParamSpec::kInt}
#define TRIBO_U(key, sect, name, unit, lo, hi, meaning) \
  ParamSpec{key, unit, lo, hi, "", meaning, [](Params& p) { return addr(p.sect.name); }, ParamSpec::kUint}
#define TRIBO_S(key, sect, name, choices, meaning) \
  ParamSpec{key, "", 0, 0, choices, meaning, [](Params& p) { return addr(p.sect.name); }, ParamSpec::kString}

const std::vector<ParamSpec>& specs() {
  static const std::vector<ParamSpec> table = {
      TRIBO_D("plant.mass_kg", plant, mass_kg, "kg", 1e-3, 1e4, "table mass m"),
      TRIBO_D("plant.c", plant, c, "1", 0.0, 100.0, "true friction scale c, eq. (5)"),
      TRIBO_D("plant.static_ratio", plant, static_ratio, "1", 1.0, 10.0,
              "breakaway friction / sliding friction at a position (>= 1)"),
      TRIBO_S("plant.profile", plant, profile, "",
              "'paper', 'ballscrew' (the realistic scenario) or a profile CSV path: the plant's true f_s(x)"),
      TRIBO_U("plant.seed", plant, seed, "1", 0, 1.8e19, "seed of the paper profile"),
      TRIBO_I("plant.paper_segments", plant, paper_segments, "1", 1, 1024, "segments of the paper profile"),
      TRIBO_D("plant.paper_period_m", plant, paper_period_m, "m", 1e-4, 100.0, "period of the paper profile"),
      TRIBO_D("plant.paper_min_n", plant, paper_min_n, "N", 1e-6, 1e6, "lowest paper segment value"),
      TRIBO_D("plant.paper_max_n", plant, paper_max_n, "N", 1e-6, 1e6, "highest paper segment value"),
      TRIBO_D("plant.ballscrew_pitch_m", plant, ballscrew_pitch_m, "m", 1e-4, 1.0, "ballscrew profile: period (lead)"),
      TRIBO_I("plant.ballscrew_segments", plant, ballscrew_segments, "1", 1, 1024, "ballscrew profile: segments per pitch"),
      TRIBO_D("plant.ballscrew_forward_n", plant, ballscrew_forward_n, "N", 1e-3, 1e6,
              "ballscrew profile: mean breakaway friction moving +x"),
      TRIBO_D("plant.ballscrew_backward_n", plant, ballscrew_backward_n, "N", 1e-3, 1e6,
              "ballscrew profile: mean breakaway friction moving -x"),
      TRIBO_D("plant.ballscrew_ripple", plant, ballscrew_ripple, "1", 0.0, 0.49,
              "ballscrew profile: relative amplitude of the first harmonic (each next one halves, 4 harmonics)"),
      TRIBO_D("plant.coulomb_ratio", plant, coulomb_ratio, "1", 0.01, 1.0,
              "Stribeck: Coulomb friction at speed / breakaway friction at rest (1 = no Stribeck effect)"),
      TRIBO_D("plant.stribeck_velocity_mps", plant, stribeck_velocity_mps, "m/s", 1e-6, 10.0, "Stribeck velocity"),
      TRIBO_D("plant.viscous_n_s_per_m", plant, viscous_n_s_per_m, "N s/m", 0.0, 1e6, "viscous friction"),
      TRIBO_S("plant.friction_model", plant, friction_model, "coulomb|lugre",
              "coulomb: the table sticks below breakaway and slides at the Stribeck curve; lugre: Canudas de Wit's "
              "bristle model on the same curve, with presliding (an elastic contact below breakaway)"),
      TRIBO_D("plant.lugre_sigma0_n_per_m", plant, lugre_sigma0_n_per_m, "N/m", 1.0, 1e10,
              "LuGre bristle stiffness sigma_0: presliding displacement = friction / sigma_0"),
      TRIBO_D("plant.lugre_sigma1_n_s_per_m", plant, lugre_sigma1_n_s_per_m, "N s/m", 0.0, 1e8,
              "LuGre bristle damping sigma_1 at rest"),
      TRIBO_D("plant.lugre_damping_speed_mps", plant, lugre_damping_speed_mps, "m/s", 1e-9, 10.0,
              "LuGre: sigma_1 fades as exp(-(v / this)^2), which keeps the model passive"),
      TRIBO_D("plant.travel_min_m", plant, travel_min_m, "m", -1e3, 1e3, "end stop at the low end (hard: the table stops dead)"),
      TRIBO_D("plant.travel_max_m", plant, travel_max_m, "m", -1e3, 1e3, "end stop at the high end"),
      TRIBO_D("plant.max_speed_mps", plant, max_speed_mps, "m/s", 1e-6, 1e4,
              "overspeed trip, as a drive's: a faster table latches zero force until `tribo enable plant`"),
      TRIBO_D("plant.encoder_resolution_m", plant, encoder_resolution_m, "m", 0.0, 1e-2,
              "position quantum of the encoder, 0 = exact; with it the velocity is the position difference per period"),
      TRIBO_D("plant.position_noise_m", plant, position_noise_m, "m", 0.0, 1e-2,
              "standard deviation of the position measurement noise (before quantisation)"),
      TRIBO_D("plant.profile_shift_m", plant, profile_shift_m, "m", -100.0, 100.0,
              "the true profile moved along x after it was measured (re-homing, thermal growth); the controller's "
              "'plant' profile is the unshifted one"),
      TRIBO_D("plant.force_limit_n", plant, force_limit_n, "N", 1e-3, 1e6,
              "the plant refuses commands beyond this force"),
      TRIBO_D("plant.initial_position_m", plant, initial_position_m, "m", -1e3, 1e3, "table position at start"),
      TRIBO_S("plant.latch_faults", plant, latch_faults, "on|off",
              "on: a stale, non-finite, out-of-range or out-of-sequence command latches zero force (off until an "
              "operator enable exists to clear it)"),
      TRIBO_S("controller.scheme", controller, scheme, "none|constant|position|asymmetric",
              "compensation scheme"),
      TRIBO_D("controller.kp_n_per_m", controller, kp_n_per_m, "N/m", 0.0, 1e7, "PD position gain, eq. (18)"),
      TRIBO_D("controller.kd_n_s_per_m", controller, kd_n_s_per_m, "N s/m", 0.0, 1e6,
              "PD velocity gain, eq. (18)"),
      TRIBO_D("controller.k", controller, k, "(s/m)^mu", 1e-9, 1e6,
              "observer gain k, eq. (7): c^ = z - k |v|^mu, so k |v|^mu has c^'s unit: 1 for the profile schemes "
              "(c^ scales f_s), N for the constant one (its c^ is a force), whose k is then in N (s/m)^mu"),
      TRIBO_D("controller.mu", controller, mu, "1", 1.0, 10.0,
              "observer exponent mu, eq. (7); >= 1 keeps |v|^(mu-1) finite at rest"),
      TRIBO_D("controller.mass_kg", controller, mass_kg, "kg", 1e-3, 1e4, "table mass the observer assumes"),
      TRIBO_D("controller.c_hat_initial", controller, c_hat_initial, "1", -1e6, 1e6, "c^ at start"),
      TRIBO_D("controller.force_limit_n", controller, force_limit_n, "N", 1e-3, 1e6, "|u| saturates here"),
      TRIBO_D("controller.c_hat_max", controller, c_hat_max, "1", 1e-3, 1e6,
              "projection of the observer: c^ stays in [0, c_hat_max] (the friction over the model profile; the "
              "constant scheme's c^, a force, in [0, c_hat_max x mean f_s]); a non-finite state resets it and faults"),
      TRIBO_D("controller.following_error_m", controller, following_error_m, "m", 1e-9, 1e3,
              "envelope: |x - x_d| beyond this (plus the growth with speed) latches zero force; the reference is a "
              "step, so this must exceed the step |reference.high_m - reference.low_m|"),
      TRIBO_D("controller.following_error_per_speed_s", controller, following_error_per_speed_s, "s", 0.0, 100.0,
              "envelope: the following-error limit grows by |v| times this (LinuxCNC's FERROR grows with speed)"),
      TRIBO_D("controller.travel_min_m", controller, travel_min_m, "m", -1e3, 1e3,
              "envelope: soft travel limit at the low end; beyond it latches zero force"),
      TRIBO_D("controller.travel_max_m", controller, travel_max_m, "m", -1e3, 1e3,
              "envelope: soft travel limit at the high end"),
      TRIBO_D("controller.max_speed_mps", controller, max_speed_mps, "m/s", 1e-6, 1e4,
              "envelope: |v| beyond this latches zero force"),
      TRIBO_S("controller.profile", controller, profile, "",
              "'plant' (the plant's profile, as if measured exactly) or a profile CSV path"),
      TRIBO_D("controller.velocity_deadband_mps", controller, velocity_deadband_mps, "m/s", 0.0, 10.0,
              "|v| at or below this is rest for the observer and the compensation (a quantised encoder's +-1 count "
              "at rest); 0 = the paper's sgn"),
      TRIBO_S("controller.observer_update", controller, observer_update, "euler|exact",
              "euler: the paper's discrete update; exact: the error dynamics solved over each sample (stable at any "
              "speed)"),
      TRIBO_S("controller.observer_input", controller, observer_input, "command|applied",
              "the observer's force input w: the controller's previous command (the paper's, right only without "
              "delay) or what the plant reports applied over the sample's interval (right with delay)"),
      TRIBO_D("controller.predict_s", controller, predict_s, "s", -1.0, 1.0,
              "the compensation looks up f_s at x + v predict_s, where the force will act (delay + half a period)"),
      TRIBO_S("controller.standstill", controller, standstill, "off|breakaway",
              "breakaway: at rest and off the setpoint, push with the breakaway force f_s(x) towards the setpoint"),
      TRIBO_D("controller.standstill_tolerance_m", controller, standstill_tolerance_m, "m", 0.0, 1.0,
              "no breakaway push within this distance of the setpoint"),
      TRIBO_D("controller.standstill_scale", controller, standstill_scale, "1", 0.0, 10.0,
              "the breakaway push is this times f_s(x) (1 for a measured breakaway profile)"),
      TRIBO_S("controller.rest_direction", controller, rest_direction, "velocity|reference",
              "velocity: at rest (|v| within the deadband) there is no compensation, sgn(0) = 0 (the paper's); "
              "reference: at rest the compensation pushes the way the reference moves, c^ sgn(x_d') f_s(x), so an "
              "axis that stops where a moving reference reverses breaks away at once (the circle's quadrant "
              "glitch); no effect on the square wave"),
      TRIBO_D("controller.standstill_speed_mps", controller, standstill_speed_mps, "m/s", 0.0, 10.0,
              "standstill=breakaway: below this speed the compensation stays at the breakaway force (creeping to the "
              "setpoint); 0 = only at rest"),
      TRIBO_I("controller.phase_candidates", controller, phase_candidates, "1", 0, 4096,
              "phase tracking: K observers on the profile shifted by (j - K/2) period / K, the best by its friction "
              "residual is used; 0 = off"),
      TRIBO_D("controller.phase_memory_s", controller, phase_memory_s, "s", 1e-3, 1e3,
              "phase tracking: residuals are weighted over this much time in motion"),
      TRIBO_I("controller.learn_bins", controller, learn_bins, "1", 0, 100000,
              "online learning of f_s (no scan needed): bins per period and direction; the compensation uses the "
              "learnt table where it has data; 0 = off"),
      TRIBO_D("controller.learn_period_m", controller, learn_period_m, "m", 0.0, 100.0,
              "online learning: the period (screw pitch); 0 = the model profile's"),
      TRIBO_I("controller.learn_max_weight", controller, learn_max_weight, "1", 1, 1000000,
              "online learning: memory per bin, samples (an exact mean of the first ones)"),
      TRIBO_D("controller.presliding_fade_m", controller, presliding_fade_m, "m", 0.0, 1.0,
              "presliding: the compensation fades in over this travel after each reversal instead of switching with "
              "sgn(v) (no limit cycle against the contact's spring); 0 = the paper's switch"),
      TRIBO_D("controller.presliding_adapt_after_m", controller, presliding_adapt_after_m, "m", 0.0, 1.0,
              "presliding: the observer learns only once the table is this far past its last reversal, where "
              "c sgn(v) f_s(x) holds; 0 = always (the paper's)"),
      TRIBO_D("controller.presliding_bristle_m", controller, presliding_bristle_m, "m", 0.0, 1.0,
              "presliding: the compensation carries a bristle state (Dahl, LuGre) of this presliding distance with "
              "f_s(x) as its level, instead of sgn(v); it holds at rest; 0 = the paper's sgn(v)"),
      TRIBO_D("controller.bumpless_step_n", controller, bumpless_step_n, "N", 1e-6, 1e6,
              "after an enable or a scheme/gain change the command slews at most this much per cycle"),
      TRIBO_S("controller.start", controller, start, "auto|enable",
              "auto: drive the first plant once its samples are consistent; enable: only after `tribo enable "
              "controller`"),
      TRIBO_S("controller.plant_loss", controller, plant_loss, "latch|resume",
              "after no plant state for 3 periods: latch zero force until `tribo enable controller`, or drive the "
              "same plant again from its next sample in sequence (a different plant always needs an enable)"),
      TRIBO_S("controller.observer_on_enable", controller, observer_on_enable, "resume|reset",
              "after an enable the observer keeps its last c^ or restarts from controller.c_hat_initial"),
      TRIBO_I("controller.consistent_samples", controller, consistent_samples, "1", 1, 100000,
              "consecutive consistent plant samples (same writer, next seq, fresh) before the plant may be driven"),
      TRIBO_S("controller.role", controller, role, "active|standby",
              "active, or hot standby: both compute every cycle, the plant applies the active one's commands "
              "(DDS exclusive ownership) and the standby's when the active one stops"),
      TRIBO_I("drive.node_id", drive, node_id, "1", 1, 127, "CANopen node id of axis 0's drive (axis a: node_id + a, on one bus)"),
      TRIBO_S("drive.transport", drive, transport, "udp|socketcan",
              "udp: CAN frames in UDP datagrams (gateways, tribo-virtual-drive); socketcan: a CAN interface"),
      TRIBO_S("drive.peer", drive, peer, "", "udp: host:port of the drive or gateway"),
      TRIBO_I("drive.local_port", drive, local_port, "1", 1, 65535, "udp: the bridge's own port"),
      TRIBO_I("drive.virtual_port", drive, virtual_port, "1", 1, 65535, "udp: where tribo-virtual-drive listens"),
      TRIBO_S("drive.can_interface", drive, can_interface, "", "socketcan: the CAN interface"),
      TRIBO_D("drive.counts_per_rev", drive, counts_per_rev, "1", 1.0, 1e9, "encoder counts per motor revolution"),
      TRIBO_D("drive.pitch_m", drive, pitch_m, "m", 1e-5, 1.0, "ballscrew lead per screw revolution"),
      TRIBO_D("drive.gear_ratio", drive, gear_ratio, "1", 1e-3, 1e3, "motor revolutions per screw revolution"),
      TRIBO_D("drive.rated_torque_nm", drive, rated_torque_nm, "N m", 1e-6, 1e4,
              "rated torque: the per-mille base of target and actual torque"),
      TRIBO_I("drive.max_torque_permille", drive, max_torque_permille, "1", 1, 32767, "0x6072, per mille"),
      TRIBO_I("drive.abort_connection_option", drive, abort_connection_option, "1", 0, 3,
              "0x6007: what the drive does when the bridge goes silent (0 none, 1 fault, 2 disable voltage, 3 quick "
              "stop)"),
      TRIBO_I("drive.quick_stop_option", drive, quick_stop_option, "1", 0, 8, "0x605A"),
      TRIBO_I("drive.watchdog_periods", drive, watchdog_periods, "1", 1, 1000,
              "tribo-virtual-drive: SYNC or RPDO missing this many periods trips 0x6007"),
      TRIBO_S("drive.simulated_friction", drive, simulated_friction, "on|off",
              "on: the bridge also maps tribo-virtual-drive's true friction (0x2001, TPDO3) into the state, so the "
              "report can score the observer; a real drive has no such object"),
      TRIBO_S("drive.rpdo1", drive, rpdo1, "", "RPDO1 mapping, index:sub:bits, comma-separated; must hold 6040, 6071"),
      TRIBO_S("drive.tpdo1", drive, tpdo1, "",
              "TPDO1 mapping; TPDO1 and TPDO2 together must hold 6041, 6064, 606C, 6077"),
      TRIBO_S("drive.tpdo2", drive, tpdo2, "", "TPDO2 mapping (may be empty)"),
      TRIBO_S("reference.shape", reference, shape, "square|sine|circle",
              "square: the paper's; sine: low to high and back once per period; circle: the ISO 230-4 circular "
              "test, axes 2k and 2k+1 as X and Y"),
      TRIBO_D("reference.low_m", reference, low_m, "m", -1e3, 1e3,
              "square wave and sine: low level; circle: where both axes start (the circle's 180 deg point)"),
      TRIBO_D("reference.high_m", reference, high_m, "m", -1e3, 1e3, "square wave and sine: high level"),
      TRIBO_D("reference.period_s", reference, period_s, "s", 1e-3, 1e5, "square wave and sine: period"),
      TRIBO_D("reference.radius_m", reference, radius_m, "m", 1e-4, 10.0, "circle: radius"),
      TRIBO_D("reference.feed_mps", reference, feed_mps, "m/s", 1e-5, 10.0, "circle: path speed (feed)"),
      TRIBO_D("reference.lead_in_s", reference, lead_in_s, "s", 0.0, 100.0,
              "circle: the feed ramps up from rest over this time (constant angular acceleration)"),
      TRIBO_D("rt.period_s", rt, period_s, "s", 1e-4, 0.1, "plant clock period (1 kHz = 0.001)"),
      TRIBO_I("rt.plant_priority", rt, plant_priority, "1", 0, 99, "SCHED_FIFO priority of the plant, 0 = none"),
      TRIBO_I("rt.controller_priority", rt, controller_priority, "1", 0, 99,
              "SCHED_FIFO priority of the controller, 0 = none"),
      TRIBO_S("rt.memory_lock", rt, memory_lock, "touched|all",
              "the real-time processes' locked memory: touched = each page from its first use on (mlockall "
              "MCL_ONFAULT; what set-up and warm-up touch stays resident, about 25 MB for the controller); all = "
              "every mapped page resident from the start (about 40 MB), so that not even a path first taken late "
              "faults"),
      TRIBO_I("rt.plant_cpu", rt, plant_cpu, "1", -1, 1023, "CPU of the plant, -1 = any"),
      TRIBO_I("rt.controller_cpu", rt, controller_cpu, "1", -1, 1023, "CPU of the controller, -1 = any"),
      TRIBO_I("rt.monitor_cpu", rt, monitor_cpu, "1", -1, 1023, "CPU of the monitor, -1 = any"),
      TRIBO_S("rt.controller_wait", rt, controller_wait, "listener|waitset",
              "controller cycle runs in the Fast DDS receive thread (listener) or a thread of ours on a WaitSet"),
      TRIBO_D("run.duration_s", run, duration_s, "s", 0.0, 1e6, "length of a timed run, 0 = until Ctrl-C"),
      TRIBO_I("run.domain_id", run, domain_id, "1", 0, 232,
              "DDS domain id (default 17: not 0, where every ROS 2 system on the network is by default)"),
      TRIBO_I("run.axes", run, axes, "1", 1, 64, "axes of the machine, served by its plant and its controller"),
      TRIBO_I("run.machine", run, machine, "1", 0, 1000000,
              "the machine's id: its plant publishes every axis of a tick in one sample keyed by it, and a "
              "controller or plant refuses another machine's samples"),
      TRIBO_S("run.out_dir", run, out_dir, "", "directory for records and reports"),
  };
  return table;
}

const ParamSpec& find_spec(const std::string& key) {
  for (const auto& s : specs()) {
    if (key == s.key) return s;
  }
  std::string known;
  for (const auto& s : specs()) known += std::string(known.empty() ? "" : ", ") + s.key;
  throw std::invalid_argument("unknown parameter '" + key + "' (known: " + known + ")");
}

void assign(const ParamSpec& spec, const std::string& text, Params& params, const std::string& where) {
  void* field = spec.field(params);
  const std::string prefix = where + spec.key + ": ";
  if (spec.kind == ParamSpec::kString) {
    const std::string choices = spec.choices;
    if (!choices.empty()) {
      bool ok = false;
      std::stringstream ss(choices);
      std::string c;
      while (std::getline(ss, c, '|')) ok = ok || c == text;
      if (!ok) throw std::invalid_argument(prefix + "'" + text + "' is not one of " + choices);
    }
    *static_cast<std::string*>(field) = text;
    return;
  }
  std::size_t used = 0;
  double value = 0.0;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size() || !std::isfinite(value)) {
    throw std::invalid_argument(prefix + "'" + text + "' is not a finite number");
  }
  if (value < spec.min || value > spec.max) {
    std::ostringstream os;
    os << prefix << value << " " << spec.unit << " is outside [" << spec.min << ", " << spec.max << "]";
    throw std::invalid_argument(os.str());
  }
  if (spec.kind != ParamSpec::kDouble && value != std::floor(value)) {
    throw std::invalid_argument(prefix + "'" + text + "' must be a whole number");
  }
  switch (spec.kind) {
    case ParamSpec::kDouble: *static_cast<double*>(field) = value; break;
    case ParamSpec::kInt: *static_cast<int*>(field) = static_cast<int>(value); break;
    case ParamSpec::kUint:
      // All digits: exact (a double holds integers exactly only up to 2^53); otherwise ("1e3") the whole,
      // in-range value checked above.
      *static_cast<std::uint64_t*>(field) = text.find_first_not_of("0123456789") == std::string::npos
                                                ? static_cast<std::uint64_t>(std::stoull(text))
                                                : static_cast<std::uint64_t>(value);
      break;
    case ParamSpec::kString: break;
  }
}

void overlay(const YAML::Node& node, const std::string& prefix, Params& params, const std::string& path) {
  if (!node.IsMap()) throw std::invalid_argument(path + ": '" + prefix + "' must be a map of parameters");
  std::map<std::string, int> seen;  // key -> line (YAML forbids a key twice in one map; yaml-cpp keeps both)
  for (const auto& kv : node) {
    // A key that is not a plain name (YAML allows maps and lists as keys: "? a: b") names no parameter.
    if (!kv.first.IsScalar()) {
      throw std::invalid_argument(path + ":" + std::to_string(kv.first.Mark().line + 1) +
                                  ": a key must be a plain parameter name");
    }
    const std::string key = prefix.empty() ? kv.first.as<std::string>() : prefix + "." + kv.first.as<std::string>();
    const int line = kv.first.Mark().line + 1;
    if (const auto [at, fresh] = seen.emplace(key, line); !fresh) {
      throw std::invalid_argument(path + ":" + std::to_string(line) + ": '" + key + "' is given twice (lines " +
                                  std::to_string(at->second) + " and " + std::to_string(line) +
                                  "): keep one of them");
    }
    if (kv.second.IsMap()) {
      overlay(kv.second, key, params, path);
    } else if (kv.second.IsScalar()) {
      const std::string where = path + ":" + std::to_string(kv.second.Mark().line + 1) + ": ";
      try {
        assign(find_spec(key), kv.second.as<std::string>(), params, where);
      } catch (const std::invalid_argument& e) {
        const std::string msg = e.what();
        throw std::invalid_argument(msg.rfind(where, 0) == 0 ? msg : where + msg);
      }
    } else {
      throw std::invalid_argument(path + ": '" + key + "' must be a single value");
    }
  }
}

std::string current_value(const ParamSpec& spec, Params& params) {
  void* f = spec.field(params);
  std::ostringstream os;
  os << std::setprecision(12);
  switch (spec.kind) {
    case ParamSpec::kDouble: os << *static_cast<double*>(f); break;
    case ParamSpec::kInt: os << *static_cast<int*>(f); break;
    case ParamSpec::kUint: os << *static_cast<std::uint64_t*>(f); break;
    case ParamSpec::kString: os << '"' << *static_cast<std::string*>(f) << '"'; break;
  }
  return os.str();
}

}  // namespace

void load_params_yaml(const std::string& path, Params& params) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("configuration file '" + path + "' cannot be read");
  std::stringstream text;
  text << in.rdbuf();
  parse_params_yaml(text.str(), path, params);
}

void parse_params_yaml(const std::string& text, const std::string& source_name, Params& params) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument("configuration file '" + source_name + "': " + e.what());
  }
  if (root.IsNull()) return;
  overlay(root, "", params, source_name);
}

void set_param(const std::string& assignment, Params& params) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw std::invalid_argument("--set expects key=value, got '" + assignment + "'");
  }
  assign(find_spec(assignment.substr(0, eq)), assignment.substr(eq + 1), params, "--set ");
}

void validate(const Params& p) {
  std::vector<std::string> problems;
  if (p.plant.paper_max_n < p.plant.paper_min_n) problems.push_back("plant.paper_max_n must be >= plant.paper_min_n");
  if (!(p.plant.travel_min_m < p.plant.travel_max_m)) problems.push_back("plant.travel_min_m must be < plant.travel_max_m");
  if (p.plant.initial_position_m < p.plant.travel_min_m || p.plant.initial_position_m > p.plant.travel_max_m) {
    problems.push_back("plant.initial_position_m must lie within plant.travel_min_m .. plant.travel_max_m");
  }
  const auto& ref = p.reference;
  const bool circle = ref.shape == "circle";
  if (!circle && ref.high_m == ref.low_m) problems.push_back("reference.high_m must differ from reference.low_m");
  // Where the reference goes: its two levels, or the circle's extent (X in [low, low + 2R], Y in [low - R, low + R]).
  const std::pair<const char*, double> setpoints[] = {
      {circle ? "reference.low_m - reference.radius_m (the circle's lowest Y)" : "reference.low_m",
       circle ? ref.low_m - ref.radius_m : ref.low_m},
      {circle ? "reference.low_m + 2 reference.radius_m (the circle's highest X)" : "reference.high_m",
       circle ? ref.low_m + 2.0 * ref.radius_m : ref.high_m}};
  for (const auto& [key, x] : setpoints) {
    if (x < p.plant.travel_min_m || x > p.plant.travel_max_m) {
      problems.push_back(std::string(key) + " = " + std::to_string(x) +
                         " m is a setpoint beyond the end stops: it must lie within plant.travel_min_m .. "
                         "plant.travel_max_m (" + std::to_string(p.plant.travel_min_m) + " .. " +
                         std::to_string(p.plant.travel_max_m) + " m)");
    }
  }
  const auto& c = p.controller;
  if (!(c.travel_min_m < c.travel_max_m)) problems.push_back("controller.travel_min_m must be < controller.travel_max_m");
  for (const auto& [key, x] : setpoints) {
    if (x < c.travel_min_m || x > c.travel_max_m) {
      problems.push_back(std::string(key) + " = " + std::to_string(x) + " m is outside the controller's soft travel "
                         "limits controller.travel_min_m .. controller.travel_max_m (" + std::to_string(c.travel_min_m) +
                         " .. " + std::to_string(c.travel_max_m) + " m): the axis would trip at once");
    }
  }
  const double step_m = std::fabs(p.reference.high_m - p.reference.low_m);
  if (ref.shape == "square" && c.following_error_m <= step_m) {
    problems.push_back("controller.following_error_m = " + std::to_string(c.following_error_m) +
                       " m must exceed the reference's step of " + std::to_string(step_m) +
                       " m (the square wave jumps by that much): the axis would trip at every step");
  }
  if (c.c_hat_initial < 0.0) problems.push_back("controller.c_hat_initial must be >= 0 (c^ is a friction scale)");
  if (p.controller.force_limit_n > p.plant.force_limit_n) {
    problems.push_back("controller.force_limit_n must not exceed plant.force_limit_n (the plant would refuse it)");
  }
  if (p.reference.period_s < 4.0 * p.rt.period_s) problems.push_back("reference.period_s must span >= 4 periods");
  if (!problems.empty()) {
    std::string msg = "invalid parameters:";
    for (const auto& s : problems) msg += "\n  " + s;
    throw std::invalid_argument(msg);
  }
}

void print_param_table(std::ostream& out) {
  Params defaults;
  out << "| key | default | unit | range | meaning |\n|---|---|---|---|---|\n";
  for (const auto& s : specs()) {
    std::ostringstream range;
    if (s.kind == ParamSpec::kString) {
      range << (std::string(s.choices).empty() ? "text" : s.choices);
    } else {
      range << s.min << " .. " << s.max;
    }
    // Markdown: a '|' inside a cell must be escaped.
    auto cell = [](std::string text) {
      for (std::size_t i = text.find('|'); i != std::string::npos; i = text.find('|', i + 2)) text.replace(i, 1, "\\|");
      return text;
    };
    out << "| " << s.key << " | " << cell(current_value(s, defaults)) << " | " << s.unit << " | " << cell(range.str())
        << " | " << cell(s.meaning) << " |\n";
  }
}

std::string params_to_yaml(const Params& params) {
  Params copy = params;
  std::ostringstream out;
  std::string section;
  for (const auto& s : specs()) {
    const std::string key = s.key;
    const auto dot = key.find('.');
    if (key.substr(0, dot) != section) {
      section = key.substr(0, dot);
      out << section << ":\n";
    }
    out << "  " << key.substr(dot + 1) << ": " << current_value(s, copy) << "\n";
  }
  return out.str();
}

namespace {
ProfileSet shifted_by(const ProfileSet& p, double shift_m) {
  if (shift_m == 0.0) return p;
  auto move = [shift_m](const FrictionProfile& f) {
    return FrictionProfile(f.period_m(), f.origin_m() + shift_m, f.values_n());
  };
  return ProfileSet{move(p.forward), move(p.backward), p.asymmetric};
}
ProfileSet unshifted_profile(const PlantParams& plant, unsigned axis) {
  if (plant.profile == "paper") {
    return paper_profile(plant.seed + axis, plant.paper_segments, plant.paper_period_m, plant.paper_min_n,
                         plant.paper_max_n);
  }
  if (plant.profile == "ballscrew") {
    BallscrewProfileSpec spec;
    spec.seed = plant.seed + axis;
    spec.pitch_m = plant.ballscrew_pitch_m;
    spec.segments = plant.ballscrew_segments;
    spec.forward_n = plant.ballscrew_forward_n;
    spec.backward_n = plant.ballscrew_backward_n;
    spec.ripple = plant.ballscrew_ripple;
    return ballscrew_profile(spec);
  }
  return load_profile_csv(plant.profile);
}
}  // namespace

ProfileSet plant_profile(const PlantParams& plant, unsigned axis, bool shifted) {
  const ProfileSet p = unshifted_profile(plant, axis);
  return shifted ? shifted_by(p, plant.profile_shift_m) : p;
}

ProfileSet controller_profile(const Params& params, unsigned axis) {
  if (params.controller.profile == "plant") return plant_profile(params.plant, axis, false);
  return load_profile_csv(params.controller.profile);
}

}  // namespace tribo
