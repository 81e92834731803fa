#pragma once
// Every parameter of tribo, with its default, unit and valid range, in one table (params.cpp). A run's
// parameters come from the defaults, then a YAML file (`--config`), then `--set key=value` flags, and are
// validated once at start-up; an unknown key or a value out of range is refused with a message naming it.
// `tribo params` prints the table.
#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

#include "tribo/common/profile.hpp"
#include "tribo/common/vocabulary.hpp"

namespace tribo {

struct PlantParams {
  double mass_kg = 1.0;            // table mass m
  double c = 1.0;                  // true friction scale c of eq. (5)
  double static_ratio = 1.0;       // breakaway friction / sliding friction at the same position
  std::string profile = "paper";   // "paper", "ballscrew" (the realistic scenario) or a profile CSV path
  std::uint64_t seed = 1;          // seed of the paper profile
  int paper_segments = 100;        // segments of the paper profile
  double paper_period_m = 1.0;     // period of the paper profile, m
  double paper_min_n = 30.0;       // lowest segment value, N
  double paper_max_n = 80.0;       // highest segment value, N
  double ballscrew_pitch_m = 0.005;    // the ballscrew profile's period (screw lead), m
  int ballscrew_segments = 500;        // segments of the ballscrew profile per pitch
  double ballscrew_forward_n = 60.0;   // mean breakaway friction moving +x, N
  double ballscrew_backward_n = 52.0;  // mean breakaway friction moving -x, N
  double ballscrew_ripple = 0.15;      // relative amplitude of the first harmonic (each next one halves)
  double coulomb_ratio = 1.0;          // Coulomb level at speed / breakaway level (Stribeck), 1 = none
  double stribeck_velocity_mps = 0.002;  // Stribeck velocity, m/s
  double viscous_n_s_per_m = 0.0;      // viscous friction, N s/m
  std::string friction_model = "coulomb";  // coulomb (sticks, slides at the Stribeck curve) | lugre (presliding)
  double lugre_sigma0_n_per_m = 1e6;       // LuGre bristle stiffness sigma_0, N/m
  double lugre_sigma1_n_s_per_m = 2e3;     // LuGre bristle damping sigma_1 at rest, N s/m
  double lugre_damping_speed_mps = 1e-3;   // sigma_1(v) = sigma_1 exp(-(v / this)^2), m/s
  double travel_min_m = -0.3;          // end stops, m: the paper's table is about a metre long
  double travel_max_m = 1.4;
  double max_speed_mps = 12.0;         // overspeed trip: faster than this latches zero force, m/s
  double encoder_resolution_m = 0.0;   // position quantum, m (0: exact); velocity then from position differences
  double position_noise_m = 0.0;       // standard deviation of measurement noise added before quantisation, m
  double profile_shift_m = 0.0;        // the true profile moved along x after it was measured (re-homing), m
  double force_limit_n = 1000.0;   // commands beyond this are refused by the plant, N
  double initial_position_m = 0.0; // table position at start, m
  std::string latch_faults = "off"; // on | off: a stale or bad command stream latches zero force
  std::string clock = "realtime";     // realtime | lockstep (idl/tribo.idl, PlantClock)
  double lockstep_timeout_s = 0.1;    // lockstep: a tick without its command lasts at most this wall time, s
  double lockstep_delay_s = 0.0;      // lockstep: command takes effect this long after its sample (plant time), s
  std::string lockstep_pace = "off";  // lockstep: on = no faster than the period
};

struct ControllerParams {
  std::string scheme = "position"; // none | constant | position | asymmetric
  double kp_n_per_m = 200.0;       // eq. (18)
  double kd_n_s_per_m = 20.0;      // eq. (18)
  double k = 1.0;                  // eq. (7), (s/m)^mu (N (s/m)^mu for the constant scheme)
  double mu = 2.0;                 // eq. (7)
  double mass_kg = 1.0;            // mass the observer assumes, kg
  double c_hat_initial = 0.0;      // c^ at start
  double force_limit_n = 400.0;    // |u| saturates here, N
  double c_hat_max = 4.0;          // projection: c^ stays in [0, c_hat_max] (constant scheme: times mean f_s), 1
  // The motion envelope (control/envelope.hpp): leaving it latches zero force for the axis.
  double following_error_m = 1.5;            // |x - x_d| limit at rest, m (must exceed the reference's step)
  double following_error_per_speed_s = 0.05; // the limit grows by |v| times this, s
  double travel_min_m = -0.2;                // soft travel limits, m
  double travel_max_m = 1.3;
  double max_speed_mps = 10.0;               // |v| limit, m/s
  double speed_limit_fraction = 0.9;         // above this x max_speed_mps the force along the motion tapers off
  std::string profile = "plant";   // "plant" (the plant's own, as if measured exactly) or a profile CSV path
  double velocity_deadband_mps = 0.0;  // |v| <= this is rest for observer and compensation (encoder noise)
  std::string observer_update = "euler";   // euler (the paper's) | exact (issue 8)
  std::string observer_input = "command";  // command: our last command (the paper's) | applied: the plant's
  double predict_s = 0.0;                  // compensation looks up f_s at x + v predict_s
  std::string standstill = "off";          // off | breakaway: breakaway compensation at rest
  double standstill_tolerance_m = 1e-6;    // no breakaway push within this of the setpoint
  double standstill_scale = 1.0;           // the push is this times f_s(x)
  std::string rest_direction = "velocity"; // velocity | reference: the compensation's direction at rest
  double standstill_speed_mps = 0.01;      // below this speed the compensation stays at the breakaway level
  double standstill_wait_s = 0.0;          // the push starts once at rest this long (0: at once)
  double standstill_ramp_s = 0.0;          // the push rises to the breakaway force over this time (0: a step)
  double standstill_elastic_m = 0.0;       // the contact yields elastically over this travel: position by it (0: off)
  double standstill_rest_speed_mps = 0.0;  // below this speed the table is at rest for the push (0: exactly 0)
  int phase_candidates = 0;                // phase tracking: observers on shifted profiles, 0 = off
  double phase_memory_s = 0.5;             // their residuals are weighted over this much motion, s
  int learn_bins = 0;                      // online learning of f_s: bins per period and direction, 0 = off
  double learn_period_m = 0.0;             // its period (the pitch), m; 0 = the model profile's
  int learn_max_weight = 200;              // its memory per bin, samples
  double presliding_fade_m = 0.0;          // compensation fades in over this travel after a reversal, m; 0 = off
  double presliding_adapt_after_m = 0.0;   // the observer learns only this far past a reversal, m; 0 = always
  double presliding_bristle_m = 0.0;       // compensation by a bristle state of this presliding distance, m; 0 = off
  double bumpless_step_n = 5.0;    // after an enable or a change the command slews at most this per cycle, N
  std::string start = "auto";      // auto | enable: drive the first plant once consistent, or only after an enable
  std::string plant_loss = "latch"; // latch | resume: after a loss, wait for an enable, or drive the same plant on
  std::string observer_on_enable = "resume"; // resume | reset: c^ after an enable
  int consistent_samples = 20;     // consecutive consistent samples before a plant may be driven
  std::string role = "active";     // active | standby: ownership strength of the commands (hot standby)
};

struct ReferenceParams {
  double low_m = 0.0;              // square wave low level, m
  double high_m = 1.1;             // square wave high level, m (paper: 1.1 m, just above the 1 m period)
  double period_s = 4.0;           // square wave period, s
  std::string shape = "square";    // square | sine | circle (control/trajectory.hpp)
  double radius_m = 0.05;          // circle: radius, m (axes 2k, 2k+1: X and Y, starting at (low, low))
  double feed_mps = 1.0 / 30.0;    // circle: path speed, m/s (2 m/min)
  double lead_in_s = 1.0;          // circle: the feed ramps up from rest over this, s
};

struct RtParams {
  double period_s = 0.001;         // plant clock period, s
  int plant_priority = 80;         // SCHED_FIFO priority of tribo-plant-sim, 0 = SCHED_OTHER
  int controller_priority = 80;    // SCHED_FIFO priority of tribo-controller, 0 = SCHED_OTHER
  int plant_cpu = 1;               // CPU of the plant, -1 = any
  int controller_cpu = 1;          // CPU of the controller, -1 = any
  int monitor_cpu = 0;             // CPU of the monitor, -1 = any
  std::string memory_lock = "touched";  // touched | all: lock pages once used, or every mapped page at start
  std::string controller_wait = "listener";  // listener | waitset: how the controller's cycle is woken
};

struct RunParams {
  double duration_s = 20.0;        // length of a timed run, s (0 = until Ctrl-C for live runs)
  int domain_id = 17;              // DDS domain (not 0: ROS 2's default)
  int axes = 1;                    // axes served by the plant and the controller (ids 0 .. axes-1)
  int machine = 0;                 // the machine's id: the key of its state and command samples
  int foxglove_port = 8765;        // the monitor's live view (Foxglove WebSocket protocol), 0 = off
  std::string out_dir = "runs/latest"; // where records and reports go
};

struct DriveParams {
  int node_id = 1;                 // CANopen node id of the drive
  std::string transport = "udp";   // udp | socketcan
  std::string peer = "127.0.0.1:15000";  // udp: the drive or Ethernet-to-CAN gateway, host:port
  int local_port = 15001;          // udp: the bridge's own port
  int virtual_port = 15000;        // udp: where tribo-virtual-drive listens
  std::string can_interface = "can0";  // socketcan: the interface
  double counts_per_rev = 10000.0; // encoder counts per motor revolution
  double pitch_m = 0.005;          // ballscrew lead, m per screw revolution
  double gear_ratio = 1.0;         // motor revolutions per screw revolution
  double rated_torque_nm = 0.1;    // the drive's rated torque (per mille base of 0x6071, 0x6077), N m
  int max_torque_permille = 32767; // 0x6072
  int abort_connection_option = 3; // 0x6007: 0 none, 1 fault, 2 disable voltage, 3 quick stop
  int quick_stop_option = 2;       // 0x605A
  int watchdog_periods = kWatchdogPeriods;  // tribo-virtual-drive: SYNC or RPDO missing this long trips 0x6007
  std::string simulated_friction = "off";  // on: read tribo-virtual-drive's true friction (TPDO3), for scoring
  std::string rpdo1 = "6040:0:16,6071:0:16";  // PDO mappings, index:sub:bits (hexadecimal index)
  std::string tpdo1 = "6041:0:16,6064:0:32";
  std::string tpdo2 = "606C:0:32,6077:0:16";
};

struct Params {
  DriveParams drive;
  PlantParams plant;
  ControllerParams controller;
  ReferenceParams reference;
  RtParams rt;
  RunParams run;
};

// Overlays a YAML file (nested maps, keys as in the table) onto `params`. Throws std::invalid_argument.
void load_params_yaml(const std::string& path, Params& params);
// The same from text (source_name names it in errors). Throws std::invalid_argument.
void parse_params_yaml(const std::string& text, const std::string& source_name, Params& params);
// Applies one "section.key=value" override. Throws std::invalid_argument.
void set_param(const std::string& assignment, Params& params);
// Checks every range and cross-field rule. Throws std::invalid_argument listing each problem.
void validate(const Params& params);
// The table: key, default, unit, range, meaning (for `tribo params` and docs/parameters.md).
void print_param_table(std::ostream& out);
// The parameters as YAML that load_params_yaml reads back (recorded with every run).
std::string params_to_yaml(const Params& params);

// Resolves the plant's true profile and the controller's model profile of an axis from the parameters. The
// paper profile of axis a is drawn from seed + a, so the axes of an XY table differ.
// plant_profile() includes plant.profile_shift_m; controller.profile = plant is the profile before the shift (as
// it was measured).
ProfileSet plant_profile(const PlantParams& plant, unsigned axis = 0, bool shifted = true);
ProfileSet controller_profile(const Params& params, unsigned axis = 0);

}  // namespace tribo
