#pragma once
// The drive section of the parameters (`tribo params`, keys drive.*): the drive bridge's and the virtual drive's
// (CiA 402 over CANopen), each member's initialiser its default. params/ composes it into the registry.
#include <array>
#include <string>

#include "tribo/common/param_registry.hpp"
#include "tribo/common/vocabulary.hpp"

namespace tribo::drive {

// drive.transport: CAN frames in UDP datagrams, or a SocketCAN interface.
enum class TransportKind { udp, socketcan };
constexpr std::array<const char*, 2> choice_names(TransportKind) { return {"udp", "socketcan"}; }

struct DriveParams {
  int node_id = 1;                 // CANopen node id of the drive
  TransportKind transport = TransportKind::udp;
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
  param::OnOff simulated_friction = param::OnOff::off;  // on: read tribo-virtual-drive's true friction (TPDO3)
  std::string rpdo1 = "6040:0:16,6071:0:16";  // PDO mappings, index:sub:bits (hexadecimal index)
  std::string tpdo1 = "6041:0:16,6064:0:32";
  std::string tpdo2 = "606C:0:32,6077:0:16";

  static param::Section<DriveParams> param_specs() {
    using D = DriveParams;
    return {
        param::number(&D::node_id, "node_id", "1", 1, 127, "CANopen node id of axis 0's drive (axis a: node_id + a, "
            "on one bus)"),
        param::choice(&D::transport, "transport", "udp: CAN frames in UDP datagrams (gateways, "
            "tribo-virtual-drive); socketcan: a CAN interface"),
        param::text(&D::peer, "peer", "udp: host:port of the drive or gateway"),
        param::number(&D::local_port, "local_port", "1", 1, 65535, "udp: the bridge's own port"),
        param::number(&D::virtual_port, "virtual_port", "1", 1, 65535, "udp: where tribo-virtual-drive listens"),
        param::text(&D::can_interface, "can_interface", "socketcan: the CAN interface"),
        param::number(&D::counts_per_rev, "counts_per_rev", "1", 1.0, 1e9, "encoder counts per motor revolution"),
        param::number(&D::pitch_m, "pitch_m", "m", 1e-5, 1.0, "ballscrew lead per screw revolution"),
        param::number(&D::gear_ratio, "gear_ratio", "1", 1e-3, 1e3, "motor revolutions per screw revolution"),
        param::number(&D::rated_torque_nm, "rated_torque_nm", "N m", 1e-6, 1e4,
            "rated torque: the per-mille base of target and actual torque"),
        param::number(&D::max_torque_permille, "max_torque_permille", "1", 1, 32767, "0x6072, per mille"),
        param::number(&D::abort_connection_option, "abort_connection_option", "1", 0, 3,
            "0x6007: what the drive does when the bridge goes silent (0 none, 1 fault, 2 disable voltage, 3 quick "
            "stop)"),
        param::number(&D::quick_stop_option, "quick_stop_option", "1", 0, 8, "0x605A"),
        param::number(&D::watchdog_periods, "watchdog_periods", "1", 1, 1000,
            "tribo-virtual-drive: SYNC or RPDO missing this many periods trips 0x6007"),
        param::choice(&D::simulated_friction, "simulated_friction", "on: the bridge also maps tribo-virtual-drive's "
            "true friction (0x2001, TPDO3) into the state, so the "
            "report can score the observer; a real drive has no such object"),
        param::text(&D::rpdo1, "rpdo1", "RPDO1 mapping, index:sub:bits, comma-separated; must hold 6040, 6071"),
        param::text(&D::tpdo1, "tpdo1", "TPDO1 mapping; TPDO1 and TPDO2 together must hold 6041, 6064, 606C, 6077"),
        param::text(&D::tpdo2, "tpdo2", "TPDO2 mapping (may be empty)")
    };
  }
};

}  // namespace tribo::drive
