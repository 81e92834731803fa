#pragma once
// A tribo topic type that refuses, and counts, samples that are not one of its own. DDS matches a writer to a
// reader by topic and type *name* only: a writer that registers another layout under tribo's type name is matched,
// and its bytes reach the reader. tribo's types are fixed-size (no sequences or strings, see idl/tribo.idl), so a
// sample of the right type has one length (and its padding); any other length, an encapsulation other than plain
// CDR, or a payload that does not deserialize, is refused here and never becomes a command or a record. The reader
// then behaves as if the sample never came (the plant's watchdog takes the safe action; the monitor's record is
// unchanged); the Participant reports the count.
#include <fastcdr/exceptions/Exception.h>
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
  // RT-safe. Plain CDR, big or little endian (the representation identifiers 0x0000 and 0x0001), which is what
  // the generated code reads; length_ok() has made sure the 4 header bytes are there.
  static bool encapsulation_ok(const unsigned char* header) noexcept {
    return header[0] == 0 && (header[1] == 0 || header[1] == 1);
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
  // no allocation, no lock. The generated deserializer returns false for a short payload but lets fastcdr's
  // BadParamException out for an unknown encapsulation or a boolean byte other than 0 or 1, and an exception
  // there ends the process (std::terminate in Fast DDS's receive thread: one malformed packet stopped the plant;
  // found by fuzz/payload_fuzz.cpp). So the encapsulation is checked first, and anything it throws is a refusal.
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    bool ok = length_ok(payload->length) && encapsulation_ok(payload->data);
    if (ok) {
      try {
        ok = PubSub::deserialize(payload, data);
      } catch (const eprosima::fastcdr::exception::Exception&) {
        ok = false;
      }
    }
    if (!ok) count();
    return ok;
  }
};

}  // namespace tribo::dds
