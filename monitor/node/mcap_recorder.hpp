#pragma once
// record.mcap beside record.csv: every sample the monitor takes, as it came over DDS (CDR, with its encapsulation
// header), on one channel per topic with an omgidl schema: idl/tribo.idl itself, compiled in at build time
// (tribo_idl.cpp.in), which Foxglove and the MCAP tools decode without extra set-up. Log times are the samples' own
// (the plant's sample time; for the latched profiles and configuration, when they arrived), on the monotonic clock
// every tribo process stamps with. The listeners call record() from Fast DDS's threads; a mutex keeps the writer to
// one at a time (the monitor is not on the loop's path). The writer is its own unit: monitor/mcap_writer.hpp. The
// same payload goes to the live view's clients (live_server.hpp).
#include <fastdds/rtps/common/SerializedPayload.h>

#include <cstdint>
#include <map>
#include <mutex>
#include <string>

#include "tribo/common/rt.hpp"
#include "live_server.hpp"
#include "tribo/monitor/mcap_writer.hpp"
#include "triboPubSubTypes.h"

namespace tribo::monitor_node {

extern const char* const kTriboIdl;  // idl/tribo.idl, as built

template <class T>
struct PubSubOf;
template <>
struct PubSubOf<msg::MachineState> {
  using type = msg::MachineStatePubSubType;
};
template <>
struct PubSubOf<msg::MachineCommand> {
  using type = msg::MachineCommandPubSubType;
};
template <>
struct PubSubOf<msg::ControllerStatusBatch> {
  using type = msg::ControllerStatusBatchPubSubType;
};
template <>
struct PubSubOf<msg::FrictionProfile> {
  using type = msg::FrictionProfilePubSubType;
};
template <>
struct PubSubOf<msg::ControllerConfig> {
  using type = msg::ControllerConfigPubSubType;
};

// The channels of the live view: every topic the monitor can take, with its type's name as registered, named
// prefix + topic (a monitor of several machines: "machine-M/" for each).
template <class T>
LiveChannel live_channel(const std::string& prefix, const char* topic) {
  return LiveChannel{prefix + topic, typename PubSubOf<T>::type().getName()};
}

class McapRecorder {
 public:
  // Setup: creates the file. live: where every sample also goes as it is recorded (nullptr: nowhere), on the
  // channel named live_prefix + topic (live_channels()). Throws std::runtime_error.
  McapRecorder(const std::string& path, LiveServer* live, std::string live_prefix = "")
      : writer_(path), live_(live), live_prefix_(std::move(live_prefix)) {}

  // One sample of `topic` (a constant of dds/topics.hpp), its sequence number and its log time, ns.
  template <class T>
  void record(const char* topic, const T& sample, std::uint64_t sequence, std::int64_t log_time_ns) {
    // The type support once per thread, not per sample: its constructor allocates (the generated key buffer), and
    // its serialize() keeps no state between calls.
    thread_local typename PubSubOf<T>::type type;
    eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(T::getCdrSerializedSize(sample)) +
                                                          4u);
    if (!type.serialize(const_cast<T*>(&sample), &payload)) return;
    const auto t = static_cast<std::uint64_t>(log_time_ns > 0 ? log_time_ns : 0);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (closed_) return;
      writer_.write(channel(topic, type.getName()), static_cast<std::uint32_t>(sequence), t, t, payload.data,
                    payload.length);
    }
    if (live_ != nullptr) live_->publish(live_prefix_ + topic, t, payload.data, payload.length);
  }

  // Writes the summary and closes the file (after the last listener has stopped). Throws std::runtime_error.
  void close() {
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
    writer_.close();
  }
  std::uint64_t messages() {
    std::lock_guard<std::mutex> lock(mutex_);
    return writer_.messages();
  }

 private:
  // The channel of a topic, added with its schema the first time a sample of it comes.
  std::uint16_t channel(const std::string& topic, const std::string& type_name) {
    auto it = channels_.find(topic);
    if (it != channels_.end()) return it->second;
    auto s = schemas_.find(type_name);
    if (s == schemas_.end()) s = schemas_.emplace(type_name, writer_.add_schema(type_name, "omgidl", kTriboIdl)).first;
    return channels_.emplace(topic, writer_.add_channel(s->second, topic, "cdr")).first->second;
  }

  std::mutex mutex_;
  mcap::Writer writer_;
  LiveServer* live_;
  std::string live_prefix_;
  std::map<std::string, std::uint16_t> schemas_;   // by type name
  std::map<std::string, std::uint16_t> channels_;  // by topic
  bool closed_ = false;
};

}  // namespace tribo::monitor_node
