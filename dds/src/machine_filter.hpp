#pragma once
// Readers of one machine's samples. Every topic of a machine carries the machine first, as its key
// (idl/tribo.idl: `@key unsigned long machine` leads MachineState, MachineCommand, ControllerStatusBatch,
// FrictionProfile and ControllerConfig), so a content filter of tribo's own reads it from the serialized sample
// without decoding the rest. Each participant registers the filter, so a Fast DDS writer of another tribo process
// evaluates a reader's filter before it sends (writer-side filtering): on a domain of several machines a controller
// receives its own plant's states, not every plant's (the status records' writer does not: participant.cpp).
// A writer that cannot filter (another vendor's) sends all,
// and the reader drops the others' before its listener sees them. Setup only, but for evaluate(), which Fast DDS
// calls in the writing thread (the 1 kHz cycle): RT-safe.
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/topic/ContentFilteredTopic.hpp>
#include <fastdds/dds/topic/IContentFilterFactory.hpp>

#include <cstdint>
#include <map>
#include <string>
#include <utility>

#include "tribo/dds/machine_key.hpp"

namespace tribo::dds {

// The filter's class name, as discovery carries it to the writers.
inline constexpr const char* kMachineFilterClass = "TRIBO_MACHINE";

class MachineTopics : public eprosima::fastdds::dds::IContentFilterFactory {
 public:
  // Registers the filter with the participant; throws std::runtime_error if Fast DDS refuses it.
  explicit MachineTopics(eprosima::fastdds::dds::DomainParticipant* participant);
  // The topic's samples of `machine` only (one filtered topic per topic and machine, made on first use).
  eprosima::fastdds::dds::ContentFilteredTopic* of(eprosima::fastdds::dds::Topic* topic, std::uint32_t machine);

  // IContentFilterFactory: a filter for the expression "machine = %0" with the machine as its parameter.
  ReturnCode_t create_content_filter(const char* filter_class_name, const char* type_name,
                                     const eprosima::fastdds::dds::TopicDataType* data_type,
                                     const char* filter_expression, const ParameterSeq& filter_parameters,
                                     eprosima::fastdds::dds::IContentFilter*& filter_instance) override;
  ReturnCode_t delete_content_filter(const char* filter_class_name,
                                     eprosima::fastdds::dds::IContentFilter* filter_instance) override;

 private:
  eprosima::fastdds::dds::DomainParticipant* participant_;
  std::map<std::pair<std::string, std::uint32_t>, eprosima::fastdds::dds::ContentFilteredTopic*> topics_;
};

}  // namespace tribo::dds
