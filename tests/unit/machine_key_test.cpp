// The machine of a serialized sample (dds/machine_key.hpp), on samples serialized by the generated types: every
// topic of a machine must carry it first, or the readers of one machine would drop or pass the wrong samples. And
// a plant clock's first tick on its phase (common/time.hpp).
#include <fastdds/rtps/common/SerializedPayload.h>
#include <gtest/gtest.h>

#include "tribo/common/time.hpp"
#include "tribo/dds/machine_key.hpp"
#include "triboPubSubTypes.h"

namespace {
using eprosima::fastrtps::rtps::SerializedPayload_t;

template <typename PubSub, typename T>
std::int64_t machine_of(T sample) {
  PubSub type;
  SerializedPayload_t payload(type.getSerializedSizeProvider(&sample)());
  EXPECT_TRUE(type.serialize(&sample, &payload));
  return tribo::dds::serialized_machine(payload.data, payload.length);
}
}  // namespace

TEST(MachineKey, EveryTopicOfAMachineCarriesItFirst) {
  using namespace tribo::msg;
  MachineState state;
  state.machine(7);
  state.seq(123456789);
  state.axes().resize(3);
  EXPECT_EQ((machine_of<MachineStatePubSubType>(state)), 7);
  MachineCommand command;
  command.machine(8);
  command.seq(5);
  EXPECT_EQ((machine_of<MachineCommandPubSubType>(command)), 8);
  ControllerStatusBatch batch;
  batch.machine(9);
  batch.ticks().resize(2);
  EXPECT_EQ((machine_of<ControllerStatusBatchPubSubType>(batch)), 9);
  FrictionProfile profile;
  profile.machine(10);
  profile.axis(3);
  EXPECT_EQ((machine_of<FrictionProfilePubSubType>(profile)), 10);
  ControllerConfig config;
  config.machine(4000000000u);
  config.axis(2);
  EXPECT_EQ((machine_of<ControllerConfigPubSubType>(config)), 4000000000);
}

TEST(MachineKey, ReadsEachEncodingThatPutsItAtAFixedPlaceAndNoOther) {
  // machine 0x01020304 after the encapsulation: little endian (CDR_LE, PLAIN_CDR2_LE), big endian, delimited.
  const unsigned char le[] = {0, 0x01, 0, 0, 0x04, 0x03, 0x02, 0x01};
  const unsigned char be[] = {0, 0x00, 0, 0, 0x01, 0x02, 0x03, 0x04};
  const unsigned char cdr2_le[] = {0, 0x07, 0, 0, 0x04, 0x03, 0x02, 0x01};
  const unsigned char delimited_le[] = {0, 0x09, 0, 0, 0x20, 0, 0, 0, 0x04, 0x03, 0x02, 0x01};
  const unsigned char parameter_list[] = {0, 0x03, 0, 0, 0x04, 0x03, 0x02, 0x01};
  EXPECT_EQ(tribo::dds::serialized_machine(le, sizeof le), 0x01020304);
  EXPECT_EQ(tribo::dds::serialized_machine(be, sizeof be), 0x01020304);
  EXPECT_EQ(tribo::dds::serialized_machine(cdr2_le, sizeof cdr2_le), 0x01020304);
  EXPECT_EQ(tribo::dds::serialized_machine(delimited_le, sizeof delimited_le), 0x01020304);
  EXPECT_EQ(tribo::dds::serialized_machine(parameter_list, sizeof parameter_list), -1);
  EXPECT_EQ(tribo::dds::serialized_machine(le, 7), -1) << "too short";
  EXPECT_EQ(tribo::dds::serialized_machine(delimited_le, 8), -1) << "too short for its DHEADER";
  EXPECT_EQ(tribo::dds::serialized_machine(nullptr, 8), -1);
}

TEST(PlantPhase, TheFirstTickIsOnItsPhaseOfThePeriodAndAtLeastTheLeadAway) {
  const std::int64_t period = 1'000'000;
  for (const std::int64_t now : {0LL, 1LL, 999'999LL, 123'456'789LL}) {
    for (const double phase : {0.0, 0.25, 0.5, 0.75}) {
      const std::int64_t t = tribo::first_tick_ns(now, period, phase, 20);
      EXPECT_GE(t, now + 20 * period);
      EXPECT_LT(t, now + 21 * period) << "the first such tick, not a later one";
      EXPECT_EQ(t % period, static_cast<std::int64_t>(phase * period)) << "now " << now << ", phase " << phase;
    }
    EXPECT_EQ(tribo::first_tick_ns(now, period, -1.0, 20), now + 20 * period) << "no phase: wherever it starts";
  }
}
