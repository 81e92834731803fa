// The parameters of section `drive`: the drive bridge's and the virtual drive's (CiA 402 over CANopen). Part of the one registry (params.hpp).
#include "param_spec.hpp"

namespace tribo::param_specs {

std::vector<ParamSpec> drive_params() {
  return {
      TRIBO_NUMBER(drive, node_id, "1", 1, 127, "CANopen node id of axis 0's drive (axis a: node_id + a, on one bus)"),
      TRIBO_TEXT(drive, transport, "udp|socketcan",
          "udp: CAN frames in UDP datagrams (gateways, tribo-virtual-drive); socketcan: a CAN interface"),
      TRIBO_TEXT(drive, peer, "", "udp: host:port of the drive or gateway"),
      TRIBO_NUMBER(drive, local_port, "1", 1, 65535, "udp: the bridge's own port"),
      TRIBO_NUMBER(drive, virtual_port, "1", 1, 65535, "udp: where tribo-virtual-drive listens"),
      TRIBO_TEXT(drive, can_interface, "", "socketcan: the CAN interface"),
      TRIBO_NUMBER(drive, counts_per_rev, "1", 1.0, 1e9, "encoder counts per motor revolution"),
      TRIBO_NUMBER(drive, pitch_m, "m", 1e-5, 1.0, "ballscrew lead per screw revolution"),
      TRIBO_NUMBER(drive, gear_ratio, "1", 1e-3, 1e3, "motor revolutions per screw revolution"),
      TRIBO_NUMBER(drive, rated_torque_nm, "N m", 1e-6, 1e4,
          "rated torque: the per-mille base of target and actual torque"),
      TRIBO_NUMBER(drive, max_torque_permille, "1", 1, 32767, "0x6072, per mille"),
      TRIBO_NUMBER(drive, abort_connection_option, "1", 0, 3,
          "0x6007: what the drive does when the bridge goes silent (0 none, 1 fault, 2 disable voltage, 3 quick "
          "stop)"),
      TRIBO_NUMBER(drive, quick_stop_option, "1", 0, 8, "0x605A"),
      TRIBO_NUMBER(drive, watchdog_periods, "1", 1, 1000,
          "tribo-virtual-drive: SYNC or RPDO missing this many periods trips 0x6007"),
      TRIBO_TEXT(drive, simulated_friction, "on|off",
          "on: the bridge also maps tribo-virtual-drive's true friction (0x2001, TPDO3) into the state, so the "
          "report can score the observer; a real drive has no such object"),
      TRIBO_TEXT(drive, rpdo1, "", "RPDO1 mapping, index:sub:bits, comma-separated; must hold 6040, 6071"),
      TRIBO_TEXT(drive, tpdo1, "",
          "TPDO1 mapping; TPDO1 and TPDO2 together must hold 6041, 6064, 606C, 6077"),
      TRIBO_TEXT(drive, tpdo2, "", "TPDO2 mapping (may be empty)"),
  };
}

}  // namespace tribo::param_specs
