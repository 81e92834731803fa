#pragma once
// A tribo topic type that refuses, and counts, samples that are not one of its own. DDS matches a writer to a
// reader by topic and type *name* only: a writer that registers another layout under tribo's type name is matched,
// and its bytes reach the reader. tribo's types are bounded (fixed arrays and bounded sequences, see
// idl/tribo.idl), so a sample of the right type has exactly the length its own contents serialize to (and its
// padding); any other length, an encapsulation other than plain CDR, a sequence longer than its bound, or a
// payload that does not deserialize, is refused here and never becomes a command or a record. The reader then
// behaves as if the sample never came (the plant's watchdog takes the safe action; the monitor's record is
// unchanged); the Participant reports the count.
#include <fastcdr/exceptions/Exception.h>
#include <fastdds/dds/topic/TopicDataType.hpp>

#include <atomic>
#include <cstdint>

#include "triboPubSubTypes.h"

namespace tribo::dds {

// The bound of a type's last member when it is a sequence (the 1 kHz types: MachineState, MachineCommand), 0 if
// it has none. The guard reads that sequence's length before deserializing, so a forged length never makes the
// deserializer grow the sample's vector (an allocation in the receive thread).
template <class T>
struct LastSequenceBound {
  static constexpr std::uint32_t value = 0;
};
template <>
struct LastSequenceBound<msg::MachineState> {
  static constexpr std::uint32_t value = TRIBO_MAX_AXES;
};
template <>
struct LastSequenceBound<msg::MachineCommand> {
  static constexpr std::uint32_t value = TRIBO_MAX_AXES;
};

// What the Participant reads of every guarded type, whatever its message.
class SampleGuard {
 public:
  std::uint64_t refused() const noexcept { return refused_.load(std::memory_order_relaxed); }
  // The length of a sample with every sequence empty: the least a sample of the type can be.
  std::uint32_t least_length() const noexcept { return least_length_; }

 protected:
  explicit SampleGuard(std::uint32_t least_length) : least_length_(least_length) {}
  // RT-safe. RTPS pads serialized data to a multiple of 4 bytes and the receiver sees the padding (Fast DDS 2.9
  // does not declare it in the encapsulation options), so a sample of the type arrives with the exact length of
  // its contents rounded up to 4. A layout that differs by less than that padding is not caught here; one longer
  // than the reader's preallocated payload (the type's bound) is dropped by Fast DDS itself.
  static bool length_ok(std::uint32_t length, std::uint32_t expected) noexcept {
    return length >= expected && length <= ((expected + 3u) & ~3u);
  }
  // RT-safe. Plain CDR, big or little endian (the representation identifiers 0x0000 and 0x0001), which is what
  // the generated code reads.
  static bool encapsulation_ok(const unsigned char* header) noexcept {
    return header[0] == 0 && (header[1] == 0 || header[1] == 1);
  }
  // RT-safe. The CDR unsigned long at `offset` bytes after the 4-byte encapsulation header (which says the
  // endianness: 1 little, 0 big).
  static std::uint32_t read_u32(const unsigned char* data, std::uint32_t offset) noexcept {
    const unsigned char* p = data + 4 + offset;
    return data[1] == 1 ? (p[0] | p[1] << 8 | p[2] << 16 | static_cast<std::uint32_t>(p[3]) << 24)
                        : (static_cast<std::uint32_t>(p[0]) << 24 | p[1] << 16 | p[2] << 8 | p[3]);
  }
  void count() noexcept { refused_.fetch_add(1, std::memory_order_relaxed); }

 private:
  std::uint32_t least_length_;
  std::atomic<std::uint64_t> refused_{0};
};

// T: a generated message; PubSub: its generated TopicDataType.
template <class T, class PubSub>
class GuardedType : public PubSub, public SampleGuard {
 public:
  // 4 bytes of encapsulation, then the message.
  GuardedType() : SampleGuard(static_cast<std::uint32_t>(T::getCdrSerializedSize(T{})) + 4u) {}

  // RT-safe (Fast DDS calls it inside take(), in whichever thread reads; the plant's command path is one): no
  // allocation when the reader's sample has its sequences' capacity reserved, no lock. The generated deserializer
  // returns false for a short payload but lets fastcdr's BadParamException out for an unknown encapsulation or a
  // boolean byte other than 0 or 1, and an exception there ends the process (std::terminate in Fast DDS's receive
  // thread: one malformed packet stopped the plant; found by fuzz/payload_fuzz.cpp). So the encapsulation is
  // checked first, and anything it throws is a refusal.
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    bool ok = payload->length >= least_length() && encapsulation_ok(payload->data);
    constexpr std::uint32_t bound = LastSequenceBound<T>::value;
    if (ok && bound > 0) ok = read_u32(payload->data, least_length() - 8u) <= bound;  // its length: the last 4
    if (ok) {
      try {
        ok = PubSub::deserialize(payload, data);
      } catch (const eprosima::fastcdr::exception::Exception&) {
        ok = false;
      }
    }
    if (ok) {
      const auto own = static_cast<std::uint32_t>(T::getCdrSerializedSize(*static_cast<T*>(data))) + 4u;
      ok = length_ok(payload->length, own);
    }
    if (!ok) count();
    return ok;
  }
};

}  // namespace tribo::dds
