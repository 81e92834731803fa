// The guarded topic types (dds/include/tribo/dds/guarded_type.hpp): every tribo message, as Fast DDS serializes
// it and as it arrives (padded to 4 bytes), passes; a payload of another length is refused and counted, even one
// the generated deserializer accepts.
#include <gtest/gtest.h>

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
  EXPECT_EQ(payload.length, guarded.expected_length());
  T out;
  EXPECT_TRUE(guarded.deserialize(&payload, &out));
  EXPECT_TRUE(out == sample);
  EXPECT_EQ(guarded.refused(), 0u);
}

msg::ActuatorCommand command() {
  msg::ActuatorCommand c;
  c.axis(1);
  c.seq(7);
  c.answers_seq(6);
  c.force_n(12.5);
  c.enable(true);
  return c;
}
}  // namespace

TEST(GuardedType, EveryTriboMessageAsFastDdsWritesItPasses) {
  passes_its_own_samples<msg::PlantState, msg::PlantStatePubSubType>({});
  passes_its_own_samples<msg::ActuatorCommand, msg::ActuatorCommandPubSubType>(command());
  passes_its_own_samples<msg::ControllerStatusBatch, msg::ControllerStatusBatchPubSubType>({});
  passes_its_own_samples<msg::FrictionProfile, msg::FrictionProfilePubSubType>({});
  passes_its_own_samples<msg::ControllerConfig, msg::ControllerConfigPubSubType>({});
  passes_its_own_samples<msg::OperatorRequest, msg::OperatorRequestPubSubType>({});
}

// A command as the guarded type writes it, and the generated type beside it.
class GuardedCommand : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(guarded.serialize(&c, &payload)); }
  dds::GuardedType<msg::ActuatorCommand, msg::ActuatorCommandPubSubType> guarded;
  msg::ActuatorCommandPubSubType plain;
  msg::ActuatorCommand c = command(), out;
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
  payload.length = ((guarded.expected_length() + 3u) & ~3u) + 1u;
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
  boolean.data[payload.length - 1] = 2;  // `enable`, the last byte, neither 0 nor 1
  EXPECT_ANY_THROW(plain.deserialize(&boolean, &out));
  EXPECT_FALSE(guarded.deserialize(&boolean, &out));
  EXPECT_EQ(guarded.refused(), 2u);
  EXPECT_TRUE(guarded.deserialize(&payload, &out)) << "the good one still passes";
}
