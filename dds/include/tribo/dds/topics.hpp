#pragma once
// Topic names and QoS profile names, defined once. The QoS itself lives in config/qos.xml.

namespace tribo::dds {

// Built with TRIBO_ROS2_NAMING (CMake option) every topic is ROS 2's "rt/" + its name, as ROS 2 maps /tribo/... .
#ifdef TRIBO_ROS2_NAMING
#define TRIBO_TOPIC(name) "rt/tribo/" name
#else
#define TRIBO_TOPIC(name) "tribo/" name
#endif
inline constexpr const char* kMachineStateTopic = TRIBO_TOPIC("machine_state");
inline constexpr const char* kMachineCommandTopic = TRIBO_TOPIC("machine_command");
inline constexpr const char* kControllerStatusTopic = TRIBO_TOPIC("controller_status");
inline constexpr const char* kFrictionProfileTopic = TRIBO_TOPIC("friction_profile");
inline constexpr const char* kControllerConfigTopic = TRIBO_TOPIC("controller_config");
inline constexpr const char* kOperatorRequestTopic = TRIBO_TOPIC("operator_request");
inline constexpr const char* kConfigRequestTopic = TRIBO_TOPIC("controller_config_request");  // ControllerConfig
#undef TRIBO_TOPIC

inline constexpr const char* kParticipantProfile = "tribo_participant";
inline constexpr const char* kCyclicWriterProfile = "tribo_cyclic_writer";    // MachineState
inline constexpr const char* kCyclicReaderProfile = "tribo_cyclic_reader";
inline constexpr const char* kCommandWriterProfile = "tribo_command_writer";  // MachineCommand: cyclic, exclusive
inline constexpr const char* kCommandReaderProfile = "tribo_command_reader";  // ownership (hot standby)
inline constexpr const char* kRecordWriterProfile = "tribo_record_writer";    // ControllerStatusBatch
inline constexpr const char* kRecordReaderProfile = "tribo_record_reader";
inline constexpr const char* kSampledReaderProfile = "tribo_sampled_reader";  // ControllerStatusBatch, newest only
inline constexpr const char* kLatchedWriterProfile = "tribo_latched_writer";  // FrictionProfile, ControllerConfig
inline constexpr const char* kLatchedReaderProfile = "tribo_latched_reader";
inline constexpr const char* kRequestWriterProfile = "tribo_request_writer";  // OperatorRequest, config requests
inline constexpr const char* kRequestReaderProfile = "tribo_request_reader";

}  // namespace tribo::dds
