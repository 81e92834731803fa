// libFuzzer target: the guarded topic types (dds/include/tribo/dds/guarded_type.hpp), which stand between the
// network and every tribo reader. The first byte picks a topic type, the rest is the payload as it would arrive.
// Whatever the bytes, deserializing must not crash; a payload it accepts has the length its contents serialize to
// (padding allowed) and no sequence beyond its bound, and what it produced serializes to exactly that length and
// reads back to the same bytes.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <memory>

#include "tribo/dds/guarded_type.hpp"
#include "triboPubSubTypes.h"

namespace {
using eprosima::fastrtps::rtps::SerializedPayload_t;

template <class T, class PubSub>
void check(const std::uint8_t* data, std::size_t size) {
  static tribo::dds::GuardedType<T, PubSub> type;
  SerializedPayload_t in(static_cast<std::uint32_t>(size));
  std::memcpy(in.data, data, size);
  in.length = static_cast<std::uint32_t>(size);
  auto sample = std::make_unique<T>();
  if (!type.deserialize(&in, sample.get())) return;
  const auto expected = static_cast<std::uint32_t>(T::getCdrSerializedSize(*sample)) + 4u;
  if (in.length < expected || in.length > ((expected + 3u) & ~3u)) std::abort();  // accepted another length
  if (expected > type.m_typeSize) std::abort();                                  // a sequence beyond its bound
  SerializedPayload_t out(expected + 8), again(expected + 8);
  if (!type.serialize(sample.get(), &out) || out.length != expected) std::abort();
  auto back = std::make_unique<T>();
  if (!type.deserialize(&out, back.get()) || !type.serialize(back.get(), &again)) std::abort();
  if (again.length != out.length || std::memcmp(again.data, out.data, out.length) != 0) std::abort();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::uint8_t* payload = data + 1;
  const std::size_t n = size - 1;
  namespace msg = tribo::msg;
  switch (data[0] % 6) {
    case 0: check<msg::MachineState, msg::MachineStatePubSubType>(payload, n); break;
    case 1: check<msg::MachineCommand, msg::MachineCommandPubSubType>(payload, n); break;
    case 2: check<msg::ControllerStatusBatch, msg::ControllerStatusBatchPubSubType>(payload, n); break;
    case 3: check<msg::FrictionProfile, msg::FrictionProfilePubSubType>(payload, n); break;
    case 4: check<msg::ControllerConfig, msg::ControllerConfigPubSubType>(payload, n); break;
    default: check<msg::OperatorRequest, msg::OperatorRequestPubSubType>(payload, n); break;
  }
  return 0;
}
