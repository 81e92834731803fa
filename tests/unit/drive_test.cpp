// The drive layer: the CiA 402 state machine over every transition of the profile's table, the statusword masks,
// the master's walk to operation enabled, CANopen frames (SDO, PDO, NMT) and the UDP framing, and the virtual
// drive's set-up, cyclic exchange and communication watchdog.
#include <gtest/gtest.h>

#include <cmath>

#include "tribo/drive/canopen.hpp"
#include "tribo/drive/cia402.hpp"
#include "tribo/drive/drive_master.hpp"
#include "tribo/drive/pdo.hpp"
#include "tribo/drive/transport.hpp"
#include "tribo/drive/virtual_drive.hpp"

using namespace tribo;
using namespace tribo::drive;

namespace {
// Puts a machine into `s` by the profile's own transitions.
DriveStateMachine in_state(State s, int quick_stop_option = 2) {
  DriveStateMachine m(quick_stop_option);
  m.boot();
  auto to = [&](std::uint16_t c) { m.on_controlword(c); };
  switch (s) {
    case State::switch_on_disabled: break;
    case State::ready_to_switch_on: to(cw::kShutdown); break;
    case State::switched_on: to(cw::kShutdown); to(cw::kSwitchOn); break;
    case State::operation_enabled: to(cw::kShutdown); to(cw::kSwitchOn); to(cw::kEnableOperation); break;
    case State::quick_stop_active:
      to(cw::kShutdown); to(cw::kSwitchOn); to(cw::kEnableOperation); to(cw::kQuickStop); break;
    case State::fault_reaction_active: m.fault(); break;
    case State::fault: m.fault(); m.fault_reaction_done(); break;
    case State::not_ready_to_switch_on: return DriveStateMachine(quick_stop_option);
  }
  EXPECT_EQ(m.state(), s);
  return m;
}

struct Transition {
  int number;
  State from;
  std::uint16_t controlword;
  State to;
  int quick_stop_option;
};
}  // namespace

class Cia402Transition : public ::testing::TestWithParam<Transition> {};

TEST_P(Cia402Transition, TakesTheProfilesTransition) {
  const Transition t = GetParam();
  DriveStateMachine m = in_state(t.from, t.quick_stop_option);
  EXPECT_EQ(m.on_controlword(t.controlword), t.number);
  EXPECT_EQ(m.state(), t.to);
  EXPECT_EQ(decode_state(m.statusword()), t.to) << "the statusword shows the new state";
}

INSTANTIATE_TEST_SUITE_P(
    Profile, Cia402Transition,
    ::testing::Values(
        Transition{2, State::switch_on_disabled, cw::kShutdown, State::ready_to_switch_on, 2},
        Transition{3, State::ready_to_switch_on, cw::kSwitchOn, State::switched_on, 2},
        Transition{4, State::switched_on, cw::kEnableOperation, State::operation_enabled, 2},
        Transition{5, State::operation_enabled, cw::kSwitchOn, State::switched_on, 2},  // disable operation
        Transition{6, State::switched_on, cw::kShutdown, State::ready_to_switch_on, 2},
        Transition{7, State::ready_to_switch_on, cw::kDisableVoltage, State::switch_on_disabled, 2},
        Transition{7, State::ready_to_switch_on, cw::kQuickStop, State::switch_on_disabled, 2},
        Transition{8, State::operation_enabled, cw::kShutdown, State::ready_to_switch_on, 2},
        Transition{9, State::operation_enabled, cw::kDisableVoltage, State::switch_on_disabled, 2},
        Transition{10, State::switched_on, cw::kDisableVoltage, State::switch_on_disabled, 2},
        Transition{10, State::switched_on, cw::kQuickStop, State::switch_on_disabled, 2},
        Transition{11, State::operation_enabled, cw::kQuickStop, State::quick_stop_active, 2},
        Transition{12, State::quick_stop_active, cw::kDisableVoltage, State::switch_on_disabled, 2},
        Transition{15, State::fault, cw::kFaultReset, State::switch_on_disabled, 2},
        Transition{16, State::quick_stop_active, cw::kEnableOperation, State::operation_enabled, 6},
        Transition{4, State::ready_to_switch_on, cw::kEnableOperation, State::operation_enabled, 2}),  // 3 + 4
    [](const auto& info) {
      return "T" + std::to_string(info.param.number) + "_" + std::to_string(info.index);
    });

TEST(Cia402, CommandsThatDoNotApplyLeaveTheStateAlone) {
  auto m = in_state(State::switch_on_disabled);
  EXPECT_EQ(m.on_controlword(cw::kEnableOperation), 0);
  EXPECT_EQ(m.state(), State::switch_on_disabled);
  auto q = in_state(State::quick_stop_active, 2);
  EXPECT_EQ(q.on_controlword(cw::kEnableOperation), 0) << "option 0..4: no way back from quick stop but through 12";
  auto f = in_state(State::fault);
  EXPECT_EQ(f.on_controlword(cw::kEnableOperation), 0);
  EXPECT_EQ(f.state(), State::fault);
}

TEST(Cia402, FaultResetActsOnTheRisingEdgeOfBit7Only) {
  auto m = in_state(State::fault);
  m.on_controlword(cw::kFaultReset);
  ASSERT_EQ(m.state(), State::switch_on_disabled);
  m.fault();
  m.fault_reaction_done();
  EXPECT_EQ(m.on_controlword(cw::kFaultReset), 0) << "bit 7 still high: no edge";
  EXPECT_EQ(m.state(), State::fault);
  m.on_controlword(cw::kDisableVoltage);
  EXPECT_EQ(m.on_controlword(cw::kFaultReset), 15);
}

TEST(Cia402, FaultsFromAnyStateGoThroughFaultReaction) {
  for (State s : {State::switch_on_disabled, State::ready_to_switch_on, State::switched_on, State::operation_enabled,
                  State::quick_stop_active}) {
    auto m = in_state(s);
    m.fault();  // 13
    EXPECT_EQ(m.state(), State::fault_reaction_active) << state_name(s);
    EXPECT_FALSE(m.torque_enabled());
    m.fault_reaction_done();  // 14
    EXPECT_EQ(m.state(), State::fault);
  }
}

TEST(Cia402, QuickStopEndsInSwitchOnDisabledForOptions0To4AndStaysFor5To8) {
  auto a = in_state(State::quick_stop_active, 2);
  a.quick_stop_done();  // 12
  EXPECT_EQ(a.state(), State::switch_on_disabled);
  auto b = in_state(State::quick_stop_active, 6);
  b.quick_stop_done();
  EXPECT_EQ(b.state(), State::quick_stop_active);
}

TEST(Cia402, StatuswordMasksDecodeEveryStateAndIgnoreTheOtherBits) {
  for (State s : {State::not_ready_to_switch_on, State::switch_on_disabled, State::ready_to_switch_on,
                  State::switched_on, State::operation_enabled, State::quick_stop_active,
                  State::fault_reaction_active, State::fault}) {
    EXPECT_EQ(decode_state(statusword_of(s)), s) << state_name(s);
    EXPECT_EQ(decode_state(statusword_of(s) | 0xFF80), s) << "warning, remote, manufacturer bits do not matter";
  }
  EXPECT_EQ(decode_state(0x0027), State::operation_enabled);
  EXPECT_EQ(decode_state(0x0007), State::quick_stop_active);
  EXPECT_FALSE(decode_state(0x0001).has_value()) << "not a state of the profile";
}

TEST(Cia402, TheMastersWalkReachesOperationEnabledFromEveryState) {
  for (State s : {State::switch_on_disabled, State::ready_to_switch_on, State::switched_on, State::operation_enabled,
                  State::quick_stop_active, State::fault}) {
    auto m = in_state(s);
    std::uint16_t c = cw::kDisableVoltage;
    for (int step = 0; step < 8 && m.state() != State::operation_enabled; ++step) {
      c = controlword_towards_enabled(m.state(), c);
      m.on_controlword(c);
      if (m.state() == State::quick_stop_active) m.quick_stop_done();
    }
    EXPECT_EQ(m.state(), State::operation_enabled) << "from " << state_name(s);
  }
}

TEST(CanOpen, ExpeditedSdoRoundTrips) {
  const CanFrame d = sdo_download(5, 0x6060, 0, 10, 1);
  EXPECT_EQ(d.id, 0x605u);
  EXPECT_EQ(d.data[0], 0x2F) << "download, expedited, 1 byte";
  const auto req = parse_sdo_request(d, 5);
  ASSERT_TRUE(req && req->download);
  EXPECT_EQ(req->index, 0x6060);
  EXPECT_EQ(req->size, 1);
  EXPECT_EQ(req->value, 10u);
  EXPECT_FALSE(parse_sdo_request(d, 6)) << "another node's";
  const auto up = parse_sdo_reply(sdo_upload_data(5, 0x6061, 0, 10, 1), 5);
  ASSERT_TRUE(up);
  EXPECT_EQ(up->kind, SdoReply::Kind::upload_data);
  EXPECT_EQ(up->value, 10u);
  const auto ab = parse_sdo_reply(sdo_abort(5, 0x1234, 0, kAbortNoObject), 5);
  ASSERT_TRUE(ab);
  EXPECT_EQ(ab->kind, SdoReply::Kind::abort);
  EXPECT_EQ(ab->value, kAbortNoObject);
  EXPECT_EQ(parse_sdo_reply(sdo_download_done(5, 0x6040, 0), 5)->kind, SdoReply::Kind::download_done);
}

TEST(Pdo, MappingsPackAndUnpackTheObjectsInOrderAndRefuseTheWrongLength) {
  std::string why;
  const auto m = parse_pdo_map("6041:0:16,6064:0:32,6077:0:16", why);
  ASSERT_TRUE(m) << why;
  EXPECT_EQ(m->bytes(), 8);
  ProcessData d;
  d.statusword = 0x0627;
  d.position = -2000000;
  d.torque_actual = -77;
  const CanFrame f = pack(*m, d, cob_tpdo1(3));
  EXPECT_EQ(f.dlc, 8);
  EXPECT_EQ(f.data[0], 0x27) << "little endian, statusword first";
  ProcessData back;
  ASSERT_TRUE(unpack(*m, f, back));
  EXPECT_EQ(back.statusword, 0x0627);
  EXPECT_EQ(back.position, -2000000);
  EXPECT_EQ(back.torque_actual, -77);
  CanFrame shorter = f;
  shorter.dlc = 6;
  EXPECT_FALSE(unpack(*m, shorter, back));
  EXPECT_EQ(to_string(*m), "6041:0:16,6064:0:32,6077:0:16");
}

TEST(Pdo, BadMappingsAreRefusedWithTheEntryNamed) {
  std::string why;
  EXPECT_FALSE(parse_pdo_map("6041:0:32", why));
  EXPECT_NE(why.find("16 bits"), std::string::npos) << why;
  EXPECT_FALSE(parse_pdo_map("6099:0:16", why));
  EXPECT_NE(why.find("6099"), std::string::npos) << why;
  EXPECT_FALSE(parse_pdo_map("6064:0:32,606C:0:32,6041:0:16", why)) << "10 bytes";
  EXPECT_FALSE(parse_pdo_map("6040-0-16", why));
}

TEST(UdpFraming, RoundTripsAndRefusesMalformedDatagrams) {
  std::uint8_t buf[kUdpFrameBytes];
  encode_udp(pack(default_tpdo1(), ProcessData{}, cob_tpdo1(1)), buf);
  const auto f = decode_udp(buf, sizeof buf);
  ASSERT_TRUE(f);
  EXPECT_EQ(f->id, 0x181u);
  EXPECT_FALSE(decode_udp(buf, sizeof buf - 1)) << "short";
  buf[4] = 9;
  EXPECT_FALSE(decode_udp(buf, sizeof buf)) << "DLC over 8";
  buf[4] = 6;
  buf[0] = 0x01;
  EXPECT_FALSE(decode_udp(buf, sizeof buf)) << "not an 11-bit identifier";
}

TEST(DriveScaling, CountsMetresAndTorqueThroughTheScrew) {
  const DriveScaling s{10000.0, 0.005, 1.0, 0.1};
  EXPECT_DOUBLE_EQ(s.counts_per_m(), 2e6);
  EXPECT_EQ(s.counts(0.5), 1000000);
  EXPECT_NEAR(s.newton_per_permille(), 0.1e-3 * 2.0 * M_PI / 0.005, 1e-12);
  EXPECT_EQ(s.permille(100.0), static_cast<std::int16_t>(std::lround(100.0 / s.newton_per_permille())));
  EXPECT_EQ(s.permille(1e9), 32767) << "saturates to INTEGER16";
}

namespace {
// A FrameTransport whose other end is a VirtualDrive, in the same thread, on a virtual clock.
class Loopback : public FrameTransport {
 public:
  explicit Loopback(VirtualDrive& d) : drive_(d) {}
  bool send(const CanFrame& f) noexcept override {
    Outbox out;
    drive_.on_frame(f, t_ns, out);
    for (int i = 0; i < out.count; ++i) queue_[(head_ + size_++) % queue_.size()] = out.frames[static_cast<std::size_t>(i)];
    return true;
  }
  bool receive(CanFrame& f, int timeout_us) noexcept override {
    if (size_ == 0 || (hold && timeout_us > 0)) return false;  // hold: the answers come after this wait
    f = queue_[head_];
    head_ = (head_ + 1) % queue_.size();
    --size_;
    return true;
  }
  std::int64_t t_ns = 0;
  bool hold = false;

 private:
  VirtualDrive& drive_;
  std::array<CanFrame, 64> queue_{};
  std::size_t head_ = 0, size_ = 0;
};

VirtualDriveConfig drive_config() {
  VirtualDriveConfig c;
  c.node = 2;
  return c;
}
ProfileSet flat(double f_n) { return ProfileSet::symmetric(FrictionProfile(0.005, 0.0, {f_n, f_n})); }
MasterConfig master_config() {
  MasterConfig mc;
  mc.node = 2;
  return mc;
}
// Periods from..to, one ms apart, with `force_n` asked for; the last period's sample.
DriveSample drive_cycles(DriveMaster& master, Loopback& link, int from, int to, double force_n) {
  DriveSample s;
  for (int k = from; k <= to; ++k) {
    link.t_ns = k * 1'000'000;
    s = master.cycle(force_n, true, 0);
  }
  return s;
}
}  // namespace

TEST(VirtualDrive, TheMasterConfiguresItEnablesItAndTheTorqueMovesTheTable) {
  VirtualDrive vd(drive_config(), flat(10.0), 0.0, 0);
  Loopback link(vd);
  MasterConfig mc = master_config();
  DriveMaster master(link, mc, drive_config().scaling);
  ASSERT_NO_THROW(master.configure());
  EXPECT_TRUE(vd.operational());
  DriveSample s = drive_cycles(master, link, 1, 5, 0.0);
  ASSERT_TRUE(s.fresh);
  EXPECT_EQ(s.state, State::operation_enabled);
  s = drive_cycles(master, link, 6, 200, 30.0);  // 30 N against 10 N of friction on 1 kg: 20 m/s^2
  EXPECT_GT(s.velocity_mps, 3.0);
  EXPECT_NEAR(s.applied_force_n, 30.0, drive_config().scaling.newton_per_permille());
  EXPECT_GT(s.position_m, 0.3);
}

// Issue 14: the virtual drive's overspeed trip (plant.max_speed_mps), as a real drive's overspeed error: the
// drive faults, torque off, and the master sees it leave operation enabled.
TEST(VirtualDrive, AnOverspeedFaultsTheDriveAndTakesTheTorqueOff) {
  VirtualDriveConfig cfg = drive_config();
  cfg.max_speed_mps = 1.0;
  VirtualDrive vd(cfg, flat(10.0), 0.0, 0);
  Loopback link(vd);
  DriveMaster master(link, master_config(), cfg.scaling);
  ASSERT_NO_THROW(master.configure());
  DriveSample s = drive_cycles(master, link, 1, 5, 0.0);
  ASSERT_EQ(s.state, State::operation_enabled);
  // 20 m/s^2: 1 m/s after 50 ms. The master's walk resets a fault by itself (the bridge latches on the drive
  // leaving operation enabled), so what is checked is the period the drive reports it.
  bool left_enabled = false;
  double fastest = 0.0;
  for (int k = 6; k <= 80 && !left_enabled; ++k) {
    s = drive_cycles(master, link, k, k, 30.0);
    fastest = std::max(fastest, vd.table().velocity_mps());
    if (s.fresh && s.state != State::operation_enabled) {
      left_enabled = true;
      EXPECT_EQ(vd.overspeed_trips(), 1u);
      EXPECT_DOUBLE_EQ(vd.torque_force_n(), 0.0) << "torque off at the trip";
    }
  }
  EXPECT_TRUE(left_enabled) << "the drive never reported the overspeed fault";
  EXPECT_LT(fastest, 1.0 + 20.0 * 2e-3) << "tripped within a period or two of passing 1 m/s";
}

TEST(VirtualDrive, AnotherMappingFromTheConfigurationWorksTheSame) {
  VirtualDrive vd(drive_config(), flat(10.0), 0.0, 0);
  Loopback link(vd);
  MasterConfig mc = master_config();
  std::string why;
  mc.tpdo1 = *parse_pdo_map("6041:0:16,6064:0:32,6077:0:16", why);  // all but the velocity in TPDO1
  mc.tpdo2 = *parse_pdo_map("606C:0:32", why);
  DriveMaster master(link, mc, drive_config().scaling);
  ASSERT_NO_THROW(master.configure());
  const DriveSample s = drive_cycles(master, link, 1, 200, 30.0);
  ASSERT_TRUE(s.fresh);
  EXPECT_GT(s.velocity_mps, 3.0);
  EXPECT_NEAR(s.applied_force_n, 30.0, drive_config().scaling.newton_per_permille());
}

TEST(VirtualDrive, ATpdoThatArrivesAfterItsPeriodIsDroppedNotTakenForTheNext) {
  VirtualDrive vd(drive_config(), flat(10.0), 0.0, 0);
  Loopback link(vd);
  MasterConfig mc = master_config();
  DriveMaster master(link, mc, drive_config().scaling);
  master.configure();
  drive_cycles(master, link, 1, 100, 30.0);
  // A period whose answer comes too late: the SYNC goes out, nothing is read.
  link.t_ns = 101'000'000;
  link.hold = true;
  const DriveSample missed = master.cycle(30.0, true, 100);
  EXPECT_FALSE(missed.fresh);
  link.hold = false;
  link.t_ns = 102'000'000;
  const DriveSample next = master.cycle(30.0, true, 100);
  ASSERT_TRUE(next.fresh);
  EXPECT_EQ(master.late_frames(), 2u) << "the two late TPDOs were dropped";
  EXPECT_NEAR(next.position_m, vd.table().position_m(), 1e-6) << "the sample is this period's, not the last one's";
}

TEST(VirtualDrive, TheMasterRefusesAMappingThatLeavesAnObjectOut) {
  VirtualDrive vd(drive_config(), flat(10.0), 0.0, 0);
  Loopback link(vd);
  MasterConfig mc = master_config();
  std::string why;
  mc.tpdo2 = *parse_pdo_map("606C:0:32", why);  // torque actual nowhere
  DriveMaster master(link, mc, drive_config().scaling);
  try {
    master.configure();
    FAIL() << "configured without torque actual";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("6077"), std::string::npos) << e.what();
  }
}

TEST(VirtualDrive, RefusesAnotherModeAndAnotherMappingWithTheStandardAbortCodes) {
  VirtualDrive vd(drive_config(), flat(10.0), 0.0, 0);
  Outbox out;
  vd.on_frame(sdo_download(2, od::kModesOfOperation, 0, 8, 1), 0, out);  // cyclic synchronous position
  ASSERT_EQ(out.count, 1);
  EXPECT_EQ(parse_sdo_reply(out.frames[0], 2)->value, kAbortValueRange);
  Outbox out2;
  vd.on_frame(sdo_download(2, od::kTpdo1Mapping, 1, 0x60710010, 4), 0, out2);  // a received object in a TPDO
  EXPECT_EQ(parse_sdo_reply(out2.frames[0], 2)->value, kAbortMapping);
  Outbox out3;
  vd.on_frame(sdo_upload(2, 0x1234, 0), 0, out3);
  EXPECT_EQ(parse_sdo_reply(out3.frames[0], 2)->value, kAbortNoObject);
}

TEST(VirtualDrive, WithoutSyncItQuickStopsOnItsOwnAndSendsAnEmergency) {
  VirtualDrive vd(drive_config(), flat(10.0), 0.0, 0);
  Loopback link(vd);
  MasterConfig mc = master_config();
  DriveMaster master(link, mc, drive_config().scaling);
  master.configure();
  drive_cycles(master, link, 1, 100, 30.0);
  ASSERT_EQ(vd.state(), State::operation_enabled);
  Outbox out;
  vd.on_idle(100'000'000 + 4'000'000, out);  // the bridge went silent for 4 periods
  EXPECT_EQ(vd.watchdog_trips(), 1u);
  EXPECT_EQ(vd.torque_force_n(), 0.0);
  ASSERT_GE(out.count, 1);
  EXPECT_EQ(out.frames[0].id, cob_emcy(2));
  EXPECT_NE(vd.state(), State::operation_enabled) << "quick stop (0x6007 = 3)";
  // The table stops on friction; the quick stop then ends in switch on disabled (0x605A = 2).
  for (int k = 1; k <= 2000 && vd.state() == State::quick_stop_active; ++k) vd.on_idle(104'000'000 + k * 1'000'000, out);
  EXPECT_EQ(vd.state(), State::switch_on_disabled);
}

TEST(VirtualDrive, UnexpectedFramesAreIgnoredAndCounted) {
  VirtualDrive vd(drive_config(), flat(10.0), 0.0, 0);
  Outbox out;
  ProcessData d;
  d.controlword = cw::kEnableOperation;
  d.target_torque = 1000;
  vd.on_frame(pack(default_rpdo1(), d, cob_rpdo1(2)), 0, out);  // PDO before NMT start and mapping
  CanFrame junk;
  junk.id = 0x7FF;
  junk.dlc = 3;
  vd.on_frame(junk, 0, out);
  EXPECT_EQ(vd.unexpected_frames(), 2u);
  EXPECT_EQ(out.count, 0);
  EXPECT_EQ(vd.state(), State::switch_on_disabled);
}

namespace {
// Two virtual drives on one bus (nodes 2 and 3), in the same thread: NMT and SYNC reach both, every other frame
// the drive of its node; `mute` drops everything one node sends.
class TwoDriveBus : public FrameTransport {
 public:
  TwoDriveBus(VirtualDrive& a, VirtualDrive& b) : drives_{&a, &b} {}
  bool send(const CanFrame& f) noexcept override {
    for (std::size_t i = 0; i < drives_.size(); ++i) {
      const std::uint8_t node = static_cast<std::uint8_t>(2 + i);
      if (f.id != kCobNmt && f.id != kCobSync && (f.id & 0x7F) != node) continue;
      Outbox out;
      drives_[i]->on_frame(f, t_ns, out);
      for (int k = 0; k < out.count && node != mute; ++k) queue_[(head_ + size_++) % queue_.size()] = out.frames[static_cast<std::size_t>(k)];
    }
    return true;
  }
  bool receive(CanFrame& f, int) noexcept override {
    if (size_ == 0) return false;
    f = queue_[head_];
    head_ = (head_ + 1) % queue_.size();
    --size_;
    return true;
  }
  std::int64_t t_ns = 0;
  std::uint8_t mute = 0;

 private:
  std::array<VirtualDrive*, 2> drives_;
  std::array<CanFrame, 64> queue_{};
  std::size_t head_ = 0, size_ = 0;
};
}  // namespace

// Issue 15: several drives per bridge. One SYNC a period for both, each drive's RPDO and TPDOs its own: opposite
// forces move the two tables apart, and a drive that stops answering leaves the other's samples fresh.
TEST(DriveBus, TwoDrivesOnOneBusShareTheSyncAndKeepTheirOwnProcessData) {
  VirtualDriveConfig c2 = drive_config(), c3 = drive_config();
  c3.node = 3;
  VirtualDrive d2(c2, flat(10.0), 0.0, 0), d3(c3, flat(10.0), 0.0, 0);
  TwoDriveBus link(d2, d3);
  MasterConfig m2 = master_config(), m3 = master_config();
  m3.node = 3;
  DriveMaster a(link, m2, c2.scaling), b(link, m3, c3.scaling);
  ASSERT_NO_THROW(a.configure());
  ASSERT_NO_THROW(b.configure());
  DriveMaster* masters[] = {&a, &b};
  DriveBus bus(link, masters, 2);
  const bool enables[] = {true, true};
  DriveSample s[2];
  auto run = [&](int from, int to, double f2, double f3) {
    const double forces[] = {f2, f3};
    for (int k = from; k <= to; ++k) {
      link.t_ns = k * 1'000'000;
      bus.cycle(forces, enables, 0, s);
    }
  };
  run(1, 5, 0.0, 0.0);
  ASSERT_TRUE(s[0].fresh && s[1].fresh);
  EXPECT_EQ(s[0].state, State::operation_enabled);
  EXPECT_EQ(s[1].state, State::operation_enabled);
  run(6, 200, 30.0, -30.0);
  EXPECT_GT(s[0].position_m, 0.3);
  EXPECT_LT(s[1].position_m, -0.3);
  EXPECT_NEAR(s[1].applied_force_n, -30.0, c3.scaling.newton_per_permille());
  EXPECT_EQ(d2.syncs(), d3.syncs()) << "one SYNC reaches both";
  EXPECT_EQ(bus.unexpected_frames(), 0u);
  EXPECT_EQ(a.unexpected_frames() + b.unexpected_frames(), 0u);
  link.mute = 3;
  run(201, 203, 0.0, 0.0);
  EXPECT_TRUE(s[0].fresh) << "node 2 still answers";
  EXPECT_FALSE(s[1].fresh) << "node 3 is silent";
}
