#pragma once
// A tribo topic type that refuses, and counts, samples that are not one of its own. DDS matches a writer to a
// reader by topic and type *name* only: a writer that registers another layout under tribo's type name is matched,
// and its bytes reach the reader. tribo's types are fixed-size (no sequences or strings, see idl/tribo.idl), so a
// sample of the right type has one length (and its padding); any other length, or a payload that does not
// deserialize, is refused here and never becomes a command or a record. The reader then behaves as if the sample never came (the
// plant's watchdog takes the safe action; the monitor's record is unchanged); the Participant reports the count.
#include <fastdds/dds/topic/TopicDataType.hpp>

#include <atomic>
#include <cstdint>

namespace tribo::dds {

// What the Participant reads of every guarded type, whatever its message.
class SampleGuard {
 public:
  std::uint64_t refused() const noexcept { return refused_.load(std::memory_order_relaxed); }
  std::uint32_t expected_length() const noexcept { return expected_length_; }

 protected:
  explicit SampleGuard(std::uint32_t expected_length) : expected_length_(expected_length) {}
  // RT-safe. RTPS pads serialized data to a multiple of 4 bytes and the receiver sees the padding (Fast DDS 2.9
  // does not declare it in the encapsulation options), so a sample of the type arrives with its exact length
  // rounded up to 4. A layout that differs by less than that padding is not caught here; a shorter one fails to
  // deserialize, and one longer than the reader's preallocated payload is dropped by Fast DDS itself.
  bool length_ok(std::uint32_t length) const noexcept {
    return length >= expected_length_ && length <= ((expected_length_ + 3u) & ~3u);
  }
  void count() noexcept { refused_.fetch_add(1, std::memory_order_relaxed); }

 private:
  std::uint32_t expected_length_;
  std::atomic<std::uint64_t> refused_{0};
};

// T: a generated message; PubSub: its generated TopicDataType.
template <class T, class PubSub>
class GuardedType : public PubSub, public SampleGuard {
 public:
  // 4 bytes of encapsulation, then the message.
  GuardedType() : SampleGuard(static_cast<std::uint32_t>(T::getCdrSerializedSize(T{})) + 4u) {}

  // RT-safe (Fast DDS calls it inside take(), in whichever thread reads; the plant's command path is one):
  // no allocation, no lock; the generated deserializer reports a short payload by returning false.
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    if (!length_ok(payload->length) || !PubSub::deserialize(payload, data)) {
      count();
      return false;
    }
    return true;
  }
};

}  // namespace tribo::dds
