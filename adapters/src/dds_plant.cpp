#include "tribo/adapters/dds_plant.hpp"

#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "tribo/common/rt.hpp"
#include "tribo/common/signals.hpp"
#include "tribo/dds/node.hpp"
#include "tribo/dds/topics.hpp"

namespace tribo::adapters {
namespace fdds = eprosima::fastdds::dds;

DdsPlant::DdsPlant(const DdsPlantConfig& config)
    : config_(config),
      participant_(config.domain_id, config.network, config.qos_file.empty() ? dds::default_qos_file() : config.qos_file, config.name,
                   config.security) {
  // Announced as a controller of its machine (dds/announced.hpp): tribo calibrate commands the plant as one does.
  writer_ = participant_.writer(dds::kMachineCommandTopic, dds::kCommandWriterProfile, nullptr,
                                dds::controller_announcement(config.machine));
  fdds::DataWriterQos qos;
  writer_->get_qos(qos);
  qos.ownership_strength().value = config.ownership_strength;
  if (writer_->set_qos(qos) != ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("cannot set the command writer's ownership strength: check the QoS file");
  }
  own_id_ = dds::writer_id(writer_->get_instance_handle());
  profiles_ = participant_.writer(dds::kFrictionProfileTopic, dds::kLatchedWriterProfile);
  command_.machine(config.machine);
  command_.axes().reserve(TRIBO_MAX_AXES);  // sized to the plant's axes in the cycle, without allocating
  incoming_.axes().reserve(TRIBO_MAX_AXES);
  state_.axes().reserve(TRIBO_MAX_AXES);
  writer_->register_instance(&command_);
  participant_.reader(config_.machine, dds::kFrictionProfileTopic, dds::kLatchedReaderProfile, &truth_listener_);
  reader_ = participant_.reader(config_.machine, dds::kMachineStateTopic, dds::kCyclicReaderProfile, nullptr,
                                fdds::StatusMask::none());
  reader_->get_statuscondition().set_enabled_statuses(fdds::StatusMask::data_available());
  waitset_.attach_condition(reader_->get_statuscondition());
  triggered_.reserve(4);
}

// The cycle. RT-safe: no allocation (the samples' axis sequences are reserved to their bound).
bool DdsPlant::take_newest() noexcept {
  bool got = false;
  while (reader_->take_next_sample(&incoming_, &info_) == ReturnCode_t::RETCODE_OK) {
    if (!info_.valid_data || incoming_.machine() != config_.machine) continue;
    axes_seen_ = static_cast<std::uint32_t>(incoming_.axes().size());
    if (config_.axis >= incoming_.axes().size()) continue;
    std::swap(state_, incoming_);
    got = true;
  }
  return got;
}

// The cycle: waits for the plant's next state (the period's wait), then converts.
bool DdsPlant::read(PlantReading& s, double timeout_s) {
  const std::int64_t deadline_ns = now_ns() + static_cast<std::int64_t>(timeout_s * 1e9);
  for (;;) {
    if (stop_requested()) {
      why_not_ = "stopped by the operator (Ctrl-C)";
      return false;
    }
    if (take_newest()) break;
    const std::int64_t left_ns = deadline_ns - now_ns();
    if (left_ns <= 0) {
      if (samples_ > 0) {
        why_not_ = "the plant went silent";
      } else if (axes_seen_ != 0) {
        why_not_ = "the plant has no axis of the number --axis gives (see its run.axes): nothing to calibrate there";
      } else {
        why_not_ = "no plant state for this machine on this domain: start tribo-plant-sim or tribo-drive-bridge "
                   "(same run.domain_id and run.machine)";
      }
      return false;
    }
    // At most 100 ms at a time, so that Ctrl-C is seen.
    const std::int64_t wait_ns = std::min<std::int64_t>(left_ns, 100'000'000);
    waitset_.wait(triggered_, eprosima::fastrtps::Duration_t(static_cast<std::int32_t>(wait_ns / 1'000'000'000),
                                                             static_cast<std::uint32_t>(wait_ns % 1'000'000'000)));
  }
  ++samples_;
  const msg::AxisState& a = state_.axes()[config_.axis];
  s.seq = state_.seq();
  s.sample_time_ns = state_.sample_time_ns();
  s.position_m = a.position_m();
  s.velocity_mps = a.velocity_mps();
  s.applied_force_n = a.applied_force_n();
  s.true_friction_n = a.true_friction_n();
  s.fault_flags = a.fault_flags();
  s.commands_missed = a.commands_missed();
  s.latched = (a.fault_flags() & msg::PLANT_FAULT_LATCHED) != 0;
  s.foreign_commands = a.command_source() != 0 && a.command_source() != own_id_;
  return true;
}

// The cycle. RT-safe: the command's axes stay within their reserved capacity.
void DdsPlant::write(double force_n, bool enable) {
  command_.axes().resize(state_.axes().size());
  for (auto& a : command_.axes()) a = msg::AxisCommand{};
  if (config_.axis < command_.axes().size()) {
    command_.axes()[config_.axis].force_n(std::isfinite(force_n) && enable ? force_n : 0.0);
    command_.axes()[config_.axis].enable(enable);
  }
  command_.seq(++seq_);
  command_.answers_seq(state_.seq());
  command_.state_sample_time_ns(state_.sample_time_ns());
  writer_->write(&command_);
}

std::optional<std::pair<ProfileSet, double>> DdsPlant::truth() {
  std::lock_guard<std::mutex> lock(truth_listener_.mutex);
  return truth_listener_.truth;
}

void DdsPlant::publish_measured(const ProfileSet& p) {
  msg::FrictionProfile m = dds::to_msg(p, config_.machine, config_.axis, msg::PROFILE_MEASURED, std::nan(""));
  profiles_->write(&m);
}

void DdsPlant::TruthListener::on_data_available(fdds::DataReader* reader) {
  msg::FrictionProfile p;
  fdds::SampleInfo info;
  while (reader->take_next_sample(&p, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data || p.machine() != machine || p.axis() != axis || p.role() != msg::PROFILE_TRUE) continue;
    try {
      auto set = dds::from_msg(p);
      std::lock_guard<std::mutex> lock(mutex);
      truth = std::make_pair(std::move(set), p.scale_c());
    } catch (const std::exception& e) {
      spdlog::warn("ignored a friction profile message: {}", e.what());
    }
  }
}

}  // namespace tribo::adapters
