# A CiA 402 servo drive behind tribo-drive-bridge (cyclic synchronous torque). Use:
#   build/tribo-drive-bridge --config config/drive.yaml            (the bridge alone, beside a running controller)
#   build/tribo up --plant bridge --config config/drive.yaml       (monitor, controller, bridge)
# Every key is in `build/tribo params`; the values below are tribo-virtual-drive's defaults, change them to your
# drive's. Start with plant.latch_faults: on and controller.start: enable on real hardware.
drive:
  node_id: 1                  # the drive's CANopen node id
  transport: socketcan        # socketcan (a CAN interface on this host) | udp (an Ethernet-to-CAN gateway)
  can_interface: can0         # socketcan: `ip link set can0 type can bitrate 1000000 && ip link set can0 up`
  peer: 192.168.1.50:15000    # udp: the gateway's address; frames are 13-byte datagrams (docs/drive.md)
  local_port: 15001           # udp: this host's port
  counts_per_rev: 10000       # encoder counts per motor revolution (the drive's position unit)
  pitch_m: 0.005              # ballscrew lead, m per revolution
  gear_ratio: 1               # motor revolutions per screw revolution
  rated_torque_nm: 0.1        # the drive's rated torque (0x6076): the per-mille base of 0x6071 and 0x6077
  max_torque_permille: 3000   # 0x6072: the drive's own torque limit
  abort_connection_option: 3  # 0x6007: quick stop when the bridge goes silent (1 fault, 2 disable voltage)
  quick_stop_option: 2        # 0x605A: quick stop ramp, then switch on disabled
  rpdo1: "6040:0:16,6071:0:16"   # PDO mappings, index:sub:bits; together they must carry 6040, 6071 (RPDO1)
  tpdo1: "6041:0:16,6064:0:32"   # and 6041, 6064, 606C, 6077 (TPDO1 + TPDO2), in any order and split
  tpdo2: "606C:0:32,6077:0:16"
plant:
  force_limit_n: 1000         # commands beyond this are refused by the bridge, as by the plant-sim
  latch_faults: "on"          # a stale or bad command stream latches zero torque until `tribo enable plant`
controller:
  start: enable               # do not drive the table until `build/tribo enable controller`
  observer_input: applied     # the torque the drive reports applied: a drive acts on a command from its next SYNC,
                              # a period late, where the paper's input (our previous command) pairs the wrong interval
  force_limit_n: 300
  # The motion envelope: set these to your table before the first enable. Leaving it latches zero torque.
  # The values below fit tribo-virtual-drive's table (the paper's: 0 .. 1.1 m strokes, 7.5 m/s peaks).
  following_error_m: 1.5      # |x - x_d| at rest, m: more than the reference's step
  following_error_per_speed_s: 0.05
  travel_min_m: -0.2          # soft travel limits, m, inside the table's end stops
  travel_max_m: 1.3
  max_speed_mps: 10           # m/s: below the drive's own overspeed trip
