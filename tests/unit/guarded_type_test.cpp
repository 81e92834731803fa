// The guarded topic types (dds/include/tribo/dds/guarded_type.hpp): every tribo message, as Fast DDS serializes
// it and as it arrives (padded to 4 bytes), passes; a payload of another length than its contents is refused and
// counted, even one the generated deserializer accepts, and so is a sequence longer than its bound.
#include <gtest/gtest.h>

#include "tribo/dds/announced.hpp"
#include "tribo/dds/guarded_type.hpp"
#include "triboPubSubTypes.h"

using eprosima::fastrtps::rtps::SerializedPayload_t;
using namespace tribo;

namespace {
template <class T, class PubSub>
void passes_its_own_samples(T sample) {
  dds::GuardedType<T, PubSub> guarded;
  SerializedPayload_t payload(guarded.m_typeSize);
  ASSERT_TRUE(guarded.serialize(&sample, &payload));
  EXPECT_EQ(payload.length, T::getCdrSerializedSize(sample) + 4u);
  T out;
  EXPECT_TRUE(guarded.deserialize(&payload, &out));
  EXPECT_TRUE(out == sample);
  EXPECT_EQ(guarded.refused(), 0u);
}

// A command for a machine of two axes.
msg::MachineCommand command() {
  msg::MachineCommand c;
  c.machine(3);
  c.seq(7);
  c.answers_seq(6);
  c.axes().resize(2);
  c.axes()[0].force_n(12.5);
  c.axes()[0].enable(true);
  c.axes()[1].force_n(-3.0);
  c.axes()[1].enable(true);
  return c;
}

msg::MachineState state(std::size_t axes) {
  msg::MachineState s;
  s.seq(11);
  s.axes().resize(axes);
  for (std::size_t a = 0; a < axes; ++a) s.axes()[a].position_m(0.001 * static_cast<double>(a));
  return s;
}

msg::ControllerStatusBatch batch() {
  msg::ControllerStatusBatch b;
  b.ticks().resize(2);
  b.ticks()[0].axis_count(2);
  b.ticks()[1].axis_count(2);
  b.axes().resize(4);
  for (std::uint32_t i = 0; i < 4; ++i) b.axes()[i].axis(i % 2);
  return b;
}
}  // namespace

TEST(GuardedType, EveryTriboMessageAsFastDdsWritesItPasses) {
  passes_its_own_samples<msg::MachineState, msg::MachineStatePubSubType>(state(1));
  passes_its_own_samples<msg::MachineState, msg::MachineStatePubSubType>(state(TRIBO_MAX_AXES));
  passes_its_own_samples<msg::MachineCommand, msg::MachineCommandPubSubType>(command());
  passes_its_own_samples<msg::ControllerStatusBatch, msg::ControllerStatusBatchPubSubType>({});
  passes_its_own_samples<msg::ControllerStatusBatch, msg::ControllerStatusBatchPubSubType>(batch());
  passes_its_own_samples<msg::FrictionProfile, msg::FrictionProfilePubSubType>({});
  passes_its_own_samples<msg::ControllerConfig, msg::ControllerConfigPubSubType>({});
  passes_its_own_samples<msg::OperatorRequest, msg::OperatorRequestPubSubType>({});
}

// A command as the guarded type writes it, and the generated type beside it.
class GuardedCommand : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(guarded.serialize(&c, &payload)); }
  dds::GuardedType<msg::MachineCommand, msg::MachineCommandPubSubType> guarded;
  msg::MachineCommandPubSubType plain;
  msg::MachineCommand c = command(), out;
  SerializedPayload_t payload{guarded.m_typeSize + 8};
};

TEST_F(GuardedCommand, AShorterPayloadIsRefusedAndCounted) {
  payload.length -= 8;
  EXPECT_FALSE(guarded.deserialize(&payload, &out));
  payload.length = 2;  // not even an encapsulation header
  EXPECT_FALSE(guarded.deserialize(&payload, &out));
  EXPECT_EQ(guarded.refused(), 2u);
}

TEST_F(GuardedCommand, ALongerPayloadTheGeneratedCodeWouldAcceptIsRefused) {
  // Another type's fields after tribo's, beyond the padding to 4 bytes.
  payload.length = ((payload.length + 3u) & ~3u) + 1u;
  EXPECT_TRUE(plain.deserialize(&payload, &out)) << "the generated deserializer reads the prefix and stops";
  EXPECT_FALSE(guarded.deserialize(&payload, &out));
  EXPECT_EQ(guarded.refused(), 1u);
}

TEST_F(GuardedCommand, TheWirePaddingToFourBytesIsAccepted) {
  ASSERT_NE(payload.length % 4, 0u) << "the command's length is not a multiple of 4: this test needs one that is not";
  while (payload.length % 4 != 0) payload.data[payload.length++] = 0;  // as the receiver sees it
  EXPECT_TRUE(guarded.deserialize(&payload, &out));
  EXPECT_TRUE(out == c);
  EXPECT_EQ(guarded.refused(), 0u);
}

// Found by fuzz/payload_fuzz.cpp: fastcdr throws for these, the generated code does not catch it, and in Fast DDS's
// receive thread that ended the process.
TEST_F(GuardedCommand, AnUnknownEncapsulationOrABadBooleanIsRefusedNotThrown) {
  SerializedPayload_t encapsulation(guarded.m_typeSize + 8);
  encapsulation.copy(&payload, false);
  encapsulation.data[1] = 4;  // not plain CDR
  EXPECT_ANY_THROW(plain.deserialize(&encapsulation, &out));
  EXPECT_FALSE(guarded.deserialize(&encapsulation, &out));
  SerializedPayload_t boolean(guarded.m_typeSize + 8);
  boolean.copy(&payload, false);
  boolean.data[payload.length - 1] = 2;  // the last axis's `enable`, the last byte, neither 0 nor 1
  EXPECT_ANY_THROW(plain.deserialize(&boolean, &out));
  EXPECT_FALSE(guarded.deserialize(&boolean, &out));
  EXPECT_EQ(guarded.refused(), 2u);
  EXPECT_TRUE(guarded.deserialize(&payload, &out)) << "the good one still passes";
}

// A sequence length beyond the bound (a forged MachineCommand of 65 axes, bytes enough behind it) is refused before
// the deserializer sees it: the reader's vector, reserved for TRIBO_MAX_AXES, never grows in the receive thread.
TEST_F(GuardedCommand, ASequenceBeyondItsBoundIsRefusedWithoutGrowingTheSample) {
  msg::MachineCommand big;
  big.axes().resize(TRIBO_MAX_AXES + 1);
  SerializedPayload_t forged(static_cast<std::uint32_t>(msg::MachineCommand::getCdrSerializedSize(big)) + 8);
  ASSERT_TRUE(plain.serialize(&big, &forged));
  out.axes().reserve(TRIBO_MAX_AXES);
  const std::size_t capacity = out.axes().capacity();
  EXPECT_FALSE(guarded.deserialize(&forged, &out));
  EXPECT_EQ(out.axes().capacity(), capacity);
  EXPECT_EQ(guarded.refused(), 1u);
  EXPECT_TRUE(plain.deserialize(&forged, &out)) << "the generated deserializer would have taken it";
}

// The least a machine's sample can be is its header and an empty sequence: fewer axes is not a shorter layout.
TEST(GuardedType, AMachineOfAnyAxisCountUpToTheBoundPasses) {
  dds::GuardedType<msg::MachineState, msg::MachineStatePubSubType> guarded;
  for (std::size_t axes : {0u, 1u, 2u, 63u, 64u}) {
    msg::MachineState s = state(axes);
    SerializedPayload_t payload(guarded.m_typeSize);
    ASSERT_TRUE(guarded.serialize(&s, &payload)) << axes;
    msg::MachineState out;
    EXPECT_TRUE(guarded.deserialize(&payload, &out)) << axes;
    EXPECT_EQ(out.axes().size(), axes);
  }
  EXPECT_EQ(guarded.refused(), 0u);
}

// Issue 25: what a command writer announced, as a plant's inbox reads it.
TEST(AnnouncedWriters, AControllerOfThisMachineIsTrustedAnyOtherWriterIsAStrangerAndAnUndescribedOneUnknown) {
  EXPECT_EQ(tribo::dds::announced_machine(tribo::dds::controller_announcement(3)), 3);
  EXPECT_EQ(tribo::dds::announced_machine(""), -1);
  EXPECT_EQ(tribo::dds::announced_machine("tribo-controller machine="), -1);
  EXPECT_EQ(tribo::dds::announced_machine("tribo-controller machine=3x"), -1);
  EXPECT_EQ(tribo::dds::announced_machine("tribo-controller machine=99999999999"), -1);
  tribo::dds::AnnouncedWriters w;
  w.note(11, 0);
  w.note(12, -1);
  w.note(13, 1);
  EXPECT_EQ(w.trust(11, 0), tribo::WriterTrust::controller);
  EXPECT_EQ(w.trust(12, 0), tribo::WriterTrust::stranger) << "no announcement";
  EXPECT_EQ(w.trust(13, 0), tribo::WriterTrust::stranger) << "another machine's controller";
  EXPECT_EQ(w.trust(13, 1), tribo::WriterTrust::controller);
  EXPECT_EQ(w.trust(14, 0), tribo::WriterTrust::unknown) << "not described by discovery yet";
  w.note(12, 0);  // its QoS changed: now it announces machine 0
  EXPECT_EQ(w.trust(12, 0), tribo::WriterTrust::controller);
  for (std::uint64_t id = 100; id < 100 + tribo::dds::AnnouncedWriters::kSlots; ++id) w.note(id, 0);
  EXPECT_EQ(w.trust(11, 0), tribo::WriterTrust::controller) << "a full table keeps what it has";
  EXPECT_EQ(w.trust(100 + tribo::dds::AnnouncedWriters::kSlots - 1, 0), tribo::WriterTrust::unknown)
      << "a writer it cannot hold stays unknown: never obeyed";
  // A writer that left frees its slot for the next (restarted controllers never fill the table).
  w.forget(12);
  EXPECT_EQ(w.trust(12, 0), tribo::WriterTrust::unknown) << "gone";
  w.note(999, 0);
  EXPECT_EQ(w.trust(999, 0), tribo::WriterTrust::controller) << "in the slot the gone writer left";
  EXPECT_EQ(w.trust(11, 0), tribo::WriterTrust::controller);
  EXPECT_EQ(w.trust(13, 1), tribo::WriterTrust::controller);
}
