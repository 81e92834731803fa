#pragma once
// Operator requests (tribo enable|disable plant|controller) arrive in a Fast DDS thread, which may be the receive
// thread that runs a cycle, and reach the cycle as two bit masks of axes: the listener only sets bits, the cycle
// takes them with an atomic exchange (or fetch_and) when it runs. RT-safe.
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include <atomic>
#include <cstdint>

#include "tribo.h"

namespace tribo::dds {

class RequestInbox : public eprosima::fastdds::dds::DataReaderListener {
 public:
  // machine: run.machine of this process; a request for another machine is not for it.
  RequestInbox(std::uint32_t machine, unsigned axes, msg::RequestTarget target)
      : all_((axes >= 64) ? ~0ULL : ((1ULL << axes) - 1)), machine_(machine), target_(target) {}
  // RT-safe: copies into members, sets bits.
  void on_data_available(eprosima::fastdds::dds::DataReader* reader) override {
    while (reader->take_next_sample(&request_, &info_) == ReturnCode_t::RETCODE_OK) {
      if (!info_.valid_data || request_.target() != target_) continue;
      if (request_.machine() >= 0 && static_cast<std::uint32_t>(request_.machine()) != machine_) continue;
      const std::uint64_t mask =
          request_.axis() < 0 ? all_ : (request_.axis() < 64 ? (1ULL << request_.axis()) & all_ : 0);
      (request_.action() == msg::ACTION_ENABLE ? enable : disable).fetch_or(mask, std::memory_order_relaxed);
    }
  }
  std::atomic<std::uint64_t> enable{0};
  std::atomic<std::uint64_t> disable{0};

 private:
  std::uint64_t all_;
  std::uint32_t machine_;
  msg::RequestTarget target_;
  msg::OperatorRequest request_;
  eprosima::fastdds::dds::SampleInfo info_;
};

}  // namespace tribo::dds
