// The virtual drive and the CANopen master against each other (drive/virtual_drive.hpp, drive_master.hpp):
// configuration, enabling, faults, late TPDOs, mappings, several drives on one bus.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <thread>

#include "tribo/drive/canopen.hpp"
#include "tribo/drive/cia402.hpp"
#include "tribo/drive/drive_master.hpp"
#include "tribo/drive/pdo.hpp"
#include "tribo/drive/transport.hpp"
#include "tribo/drive/virtual_drive.hpp"

using namespace tribo;
using namespace tribo::drive;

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
  c.table.travel_min_m = -1e3;  // no end stop in the way of these tests
  c.table.travel_max_m = 1e3;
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

// A period whose thread is held up past its wait (here: pre-empted for 150 us before each read, against a 100 us
// wait) still takes the answers that are already queued: they answered this SYNC. Breaking off once the wait was
// over left the second TPDO unread, for the next period to drop as late (a unit test saw 3 late frames for 2 on a
// stalling VM).
TEST(VirtualDrive, AnswersAlreadyQueuedWhenTheWaitIsOverStillCount) {
  class SlowLink : public Loopback {
   public:
    using Loopback::Loopback;
    bool receive(CanFrame& f, int timeout_us) noexcept override {
      std::this_thread::sleep_for(std::chrono::microseconds(150));
      return Loopback::receive(f, timeout_us);
    }
  };
  VirtualDrive vd(drive_config(), flat(10.0), 0.0, 0);
  SlowLink link(vd);
  DriveMaster master(link, master_config(), drive_config().scaling);
  master.configure();
  DriveSample s;
  for (int k = 1; k <= 20; ++k) {
    link.t_ns = k * 1'000'000;
    s = master.cycle(30.0, true, 100);
    EXPECT_TRUE(s.fresh) << "period " << k;
  }
  EXPECT_EQ(master.late_frames(), 0u);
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
