#pragma once
// The subcommands of `tribo` that drive running processes: `tribo up` (up.cpp) and the request clients `tribo
// enable|disable` and `tribo configure` (requests.cpp). The command line is tribo_main.cpp.
#include <optional>
#include <string>
#include <vector>

namespace tribo::commands {

struct UpOptions {
  std::vector<std::string> configs;  // YAML files, in order
  std::vector<std::string> sets;     // section.key=value overrides
  std::optional<double> duration_s;  // unset: run.duration_s; 0: until Ctrl-C; never negative (the parser checks)
  std::string out;                   // empty: run.out_dir
  bool monitor = true;
  bool raw_topics = false;
  std::string qos;
  std::string secure_dir;            // DDS-Security key directory, empty = off
  bool standby = false;
  std::string plant = "sim";         // sim | bridge | virtual-drive
  bool lockstep = false;             // plant.clock = lockstep; the duration is the plant's time
  bool realtime_pace = false;        // lockstep no faster than the period (plant.lockstep_pace = on)
  int machines = 1;                  // machines run.machine .. run.machine + machines - 1, each its own processes
};
// Starts monitor, controller(s) and plant, each when the one before is ready; stops them in reverse. 0 on success.
int up(const UpOptions& options);

// The machines a request addresses: one (its run.machine: --machine M, or a --set run.machine=M), every machine on
// the domain ("all"), or, when the operator names none, the one machine the domain has (with several, the request
// asks which instead).
struct MachineChoice {
  std::string text;  // "" (the only one), "all", or a machine's id
};

struct RequestOptions {
  std::string target = "plant";  // plant | controller
  bool enable = true;
  int axis = -1;                 // -1: every axis
  MachineChoice machine;
  std::vector<std::string> sets;
  std::string qos;
  std::string secure_dir;
  double timeout_s = 3.0;
};
// tribo enable|disable plant|controller: an OperatorRequest and the answer read back. 0 when every addressed axis
// shows the asked-for state.
int request(const RequestOptions& options);

struct ConfigureOptions {
  int axis = -1;
  MachineChoice machine;
  std::string scheme;
  std::optional<double> kp, kd, k, mu;
  std::vector<std::string> sets;
  std::string qos;
  std::string secure_dir;
  double timeout_s = 3.0;
};
// tribo configure: a new scheme or gains for a running controller; 0 once the new revision is in effect.
int configure(const ConfigureOptions& options);

}  // namespace tribo::commands
