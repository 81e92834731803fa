// The drive layer: the CiA 402 state machine over every transition of the profile's table, the statusword masks,
// the master's walk to operation enabled, CANopen frames (SDO, PDO, NMT), the UDP framing and the scaling. The
// virtual drive against the master: drive_master_test.cpp.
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
