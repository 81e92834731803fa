#pragma once
// Fast DDS's log messages in tribo's log (Participant registers it). Non-RT: Fast DDS's logging thread.
#include <fastdds/dds/log/Log.hpp>

#include <cstdint>
#include <map>
#include <string>

namespace tribo::dds {

// Samples Fast DDS dropped because they were longer than the reader's preallocated payload, in this process so
// far: counted from its log (the message is all it gives). Thread-safe.
std::uint64_t fastdds_oversized_samples();

// Fast DDS's messages into tribo's log, with its category. A message that repeats (Fast DDS logs one error per
// dropped sample) is shown at its 1st, 10th, 100th, ... occurrence, with the count, so a flood of bad samples
// cannot flood the log.
class FastDdsLog : public eprosima::fastdds::dds::LogConsumer {
 public:
  void Consume(const eprosima::fastdds::dds::Log::Entry& entry) override;

 private:
  std::map<std::string, std::uint64_t> seen_;
  std::uint64_t departures_ = 0;  // warnings about departing participants without security
};

}  // namespace tribo::dds
