#pragma once
// The plant over DDS behind the plant interface (common/plant_interface.hpp), as a controller sees it:
// MachineState in, MachineCommand out, for one axis of one machine (the command holds every axis of the machine,
// the others at zero force and disabled). A plant-sim or a drive bridge may be behind it. The caller's thread is
// the cycle: read() waits on a WaitSet for the machine's next state (no listener, no receive-thread work).
// `tribo calibrate` drives it; its commands carry a low ownership strength, so that a running controller keeps
// the plant and the caller sees PlantReading::foreign_commands.
#include <fastdds/dds/core/condition/WaitSet.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>

#include "tribo/common/plant_interface.hpp"
#include "tribo/dds/participant.hpp"
#include "tribo/dds/security.hpp"
#include "triboPubSubTypes.h"

namespace tribo::adapters {

struct DdsPlantConfig {
  int domain_id = 17;
  Network network = Network::host;  // run.network
  std::string qos_file;         // empty: the default QoS file
  std::string name = "tribo-calibrate";
  dds::Security security;
  std::uint32_t machine = 0;
  unsigned axis = 0;
  int ownership_strength = 10;  // below every controller's (50 standby, 100 active)
};

class DdsPlant final : public PlantInterface {
 public:
  // Setup: the participant, the command writer (registered), the state reader on a WaitSet, the profile topic.
  // Throws std::runtime_error with what to fix.
  explicit DdsPlant(const DdsPlantConfig& config);

  // The cycle. Waits up to timeout_s for the machine's next state with this axis; takes the newest. false: none
  // came, or Ctrl-C (stop_requested()). No allocation: the samples are preallocated.
  bool read(PlantReading& sample, double timeout_s) override;
  // The cycle: the command answering the last state read.
  void write(double force_n, bool enable) override;
  const char* why_not() const noexcept override { return why_not_; }
  // Non-RT: the plant's true profile of this axis and its c, if a simulator published them.
  std::optional<std::pair<ProfileSet, double>> truth() override;
  void publish_measured(const ProfileSet& profile) override;

 private:
  struct TruthListener : eprosima::fastdds::dds::DataReaderListener {
    TruthListener(std::uint32_t machine, unsigned axis) : machine(machine), axis(axis) {}
    void on_data_available(eprosima::fastdds::dds::DataReader* reader) override;
    std::uint32_t machine;
    unsigned axis;
    std::mutex mutex;
    std::optional<std::pair<ProfileSet, double>> truth;
  };
  // Takes every state waiting; true if one of them was this machine's with this axis (the newest is in state_).
  bool take_newest() noexcept;

  DdsPlantConfig config_;
  TruthListener truth_listener_{config_.machine, config_.axis};
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
  eprosima::fastdds::dds::DataWriter* profiles_ = nullptr;
  eprosima::fastdds::dds::DataReader* reader_ = nullptr;
  eprosima::fastdds::dds::WaitSet waitset_;
  eprosima::fastdds::dds::ConditionSeq triggered_;
  std::uint64_t own_id_ = 0;
  msg::MachineState incoming_, state_;
  eprosima::fastdds::dds::SampleInfo info_;
  msg::MachineCommand command_;
  std::uint64_t seq_ = 0;
  std::uint64_t samples_ = 0;
  std::uint32_t axes_seen_ = 0;  // the plant's axes, from its newest state
  const char* why_not_ = "";
  // Last: destroyed first, so its readers stop calling truth_listener_ before any member goes.
  dds::Participant participant_;
};

}  // namespace tribo::adapters
