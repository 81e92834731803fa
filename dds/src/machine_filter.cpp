#include "machine_filter.hpp"

#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/topic/IContentFilter.hpp>

#include <cstdlib>
#include <cstring>
#include <stdexcept>

#include "tribo/dds/participant.hpp"

namespace tribo::dds {
namespace fdds = eprosima::fastdds::dds;

namespace {
constexpr const char* kExpression = "machine = %0";

class MachineFilter final : public fdds::IContentFilter {
 public:
  explicit MachineFilter(std::uint32_t machine) : machine_(machine) {}
  // RT-safe: reads 4 bytes of the sample.
  bool evaluate(const SerializedPayload& payload, const FilterSampleInfo&, const GUID_t&) const override {
    const std::int64_t m = serialized_machine(payload.data, payload.length);
    return m < 0 || static_cast<std::uint32_t>(m) == machine_;
  }

 private:
  std::uint32_t machine_;
};

// "0" .. "4294967295", nothing else.
bool parse_machine(const char* text, std::uint32_t& machine) {
  if (text == nullptr || *text < '0' || *text > '9' || std::strlen(text) > 10) return false;
  char* end = nullptr;
  const unsigned long long m = std::strtoull(text, &end, 10);
  if (*end != '\0' || m > 0xFFFFFFFFull) return false;
  machine = static_cast<std::uint32_t>(m);
  return true;
}
}  // namespace

std::int64_t serialized_machine(const unsigned char* data, std::uint32_t length) noexcept {
  if (data == nullptr || length < 8) return -1;
  // RTPS encapsulation identifiers (DDS-XTypes 1.3, 7.6.3.1.2): CDR_BE/LE 0x0000/0x0001, PLAIN_CDR2 0x0006/0x0007,
  // DELIMITED_CDR2 0x0008/0x0009 (a 4-byte DHEADER first); the parameter lists (0x0002/3, 0x000a/b) carry no
  // member at a fixed place.
  if (data[0] != 0) return -1;
  std::uint32_t offset = 4;
  switch (data[1]) {
    case 0x00: case 0x01: case 0x06: case 0x07: break;
    case 0x08: case 0x09: offset = 8; break;
    default: return -1;
  }
  if (length < offset + 4) return -1;
  const unsigned char* p = data + offset;
  const bool little = (data[1] & 1) != 0;
  const std::uint32_t m = little ? (p[0] | p[1] << 8 | p[2] << 16 | static_cast<std::uint32_t>(p[3]) << 24)
                                 : (static_cast<std::uint32_t>(p[0]) << 24 | p[1] << 16 | p[2] << 8 | p[3]);
  return m;
}

std::string topic_name(const fdds::DataReader* reader) {
  const fdds::TopicDescription* t = reader->get_topicdescription();
  const auto* filtered = dynamic_cast<const fdds::ContentFilteredTopic*>(t);
  return filtered != nullptr ? filtered->get_related_topic()->get_name() : t->get_name();
}

MachineTopics::MachineTopics(fdds::DomainParticipant* participant) : participant_(participant) {
  if (participant_->register_content_filter_factory(kMachineFilterClass, this) != ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("cannot register tribo's machine filter with the DDS participant");
  }
}

fdds::ContentFilteredTopic* MachineTopics::of(fdds::Topic* topic, std::uint32_t machine) {
  const auto key = std::make_pair(topic->get_name(), machine);
  auto it = topics_.find(key);
  if (it != topics_.end()) return it->second;
  fdds::ContentFilteredTopic* filtered = participant_->create_contentfilteredtopic(
      topic->get_name() + "/machine_" + std::to_string(machine), topic, kExpression, {std::to_string(machine)},
      kMachineFilterClass);
  if (filtered == nullptr) {
    throw std::runtime_error("cannot create the filtered topic of machine " + std::to_string(machine) + " on " +
                             topic->get_name());
  }
  topics_.emplace(key, filtered);
  return filtered;
}

fdds::IContentFilterFactory::ReturnCode_t MachineTopics::create_content_filter(
    const char* filter_class_name, const char*, const fdds::TopicDataType*, const char* filter_expression,
    const ParameterSeq& filter_parameters, fdds::IContentFilter*& filter_instance) {
  std::uint32_t machine = 0;
  // An update (new parameters) may come without the expression, and hands back the filter it has.
  const bool expression_ok = filter_expression != nullptr ? std::strcmp(filter_expression, kExpression) == 0
                                                          : filter_instance != nullptr;
  if (std::strcmp(filter_class_name, kMachineFilterClass) != 0 || !expression_ok || filter_parameters.length() != 1 ||
      !parse_machine(filter_parameters[0], machine)) {
    return ReturnCode_t::RETCODE_BAD_PARAMETER;
  }
  // Every filter of this class is one of ours (IContentFilter has no virtual destructor).
  delete static_cast<MachineFilter*>(filter_instance);
  filter_instance = new MachineFilter(machine);
  return ReturnCode_t::RETCODE_OK;
}

fdds::IContentFilterFactory::ReturnCode_t MachineTopics::delete_content_filter(const char*,
                                                                              fdds::IContentFilter* filter_instance) {
  delete static_cast<MachineFilter*>(filter_instance);
  return ReturnCode_t::RETCODE_OK;
}

}  // namespace tribo::dds
