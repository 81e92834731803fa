#include "tribo/dds/participant.hpp"

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <cstdlib>
#include <regex>
#include <filesystem>
#include <stdexcept>

#include "tribo/dds/topics.hpp"
#include "triboPubSubTypes.h"

namespace tribo::dds {
namespace fdds = eprosima::fastdds::dds;

std::string default_qos_file() {
  if (const char* env = std::getenv("TRIBO_QOS_FILE")) return env;
  return TRIBO_DEFAULT_QOS_FILE;
}

namespace {
struct TopicType {
  const char* topic;
  fdds::TopicDataType* (*make)();
};
const TopicType kTopicTypes[] = {
    {kPlantStateTopic, [] { return static_cast<fdds::TopicDataType*>(new msg::PlantStatePubSubType()); }},
    {kActuatorCommandTopic, [] { return static_cast<fdds::TopicDataType*>(new msg::ActuatorCommandPubSubType()); }},
    {kControllerStatusTopic,
     [] { return static_cast<fdds::TopicDataType*>(new msg::ControllerStatusBatchPubSubType()); }},
    {kFrictionProfileTopic, [] { return static_cast<fdds::TopicDataType*>(new msg::FrictionProfilePubSubType()); }},
    {kControllerConfigTopic,
     [] { return static_cast<fdds::TopicDataType*>(new msg::ControllerConfigPubSubType()); }},
    {kOperatorRequestTopic, [] { return static_cast<fdds::TopicDataType*>(new msg::OperatorRequestPubSubType()); }},
    {kConfigRequestTopic, [] { return static_cast<fdds::TopicDataType*>(new msg::ControllerConfigPubSubType()); }},
};
}  // namespace

Participant::Participant(int domain_id, const std::string& qos_file, const std::string& name, const Security& security) {
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  if (!std::filesystem::exists(qos_file)) {
    throw std::runtime_error("QoS file '" + qos_file + "' not found: pass --qos FILE or set TRIBO_QOS_FILE");
  }
  if (factory->load_XML_profiles_file(qos_file) != ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("QoS file '" + qos_file + "' could not be loaded: check its XML");
  }
  fdds::DomainParticipantQos qos;
  if (factory->get_participant_qos_from_profile(kParticipantProfile, qos) != ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("QoS file '" + qos_file + "' has no participant profile '" +
                             std::string(kParticipantProfile) + "'");
  }
  qos.name(name);
  if (security.enabled()) {
    check_keys(security);
    apply_security(security, qos);
    // Fast DDS reports a participant that fails authentication with a warning only: show warnings, but not the
    // crypto plugin's, which warns "No key material yet" for every sample until the keys are exchanged (19 852
    // times in a 5 s run).
    fdds::Log::SetVerbosity(fdds::Log::Kind::Warning);
    fdds::Log::SetCategoryFilter(std::regex("^(?!SECURITY_CRYPTO).*"));
  }
  participant_ = factory->create_participant(static_cast<fdds::DomainId_t>(domain_id), qos);
  if (participant_ == nullptr) {
    throw std::runtime_error("cannot create the DDS participant on domain " + std::to_string(domain_id) +
                             (security.enabled() ? " with security (role " + security.role + ", keys in " +
                                                       security.dir + "): see Fast DDS's messages above"
                                                 : std::string()));
  }
  for (const auto& t : kTopicTypes) {
    fdds::TypeSupport type(t.make());
    type.register_type(participant_);
    fdds::Topic* topic = participant_->create_topic(t.topic, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    if (topic == nullptr) throw std::runtime_error(std::string("cannot create topic ") + t.topic);
    topics_[t.topic] = topic;
  }
  publisher_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (publisher_ == nullptr || subscriber_ == nullptr) throw std::runtime_error("cannot create publisher/subscriber");
}

Participant::~Participant() {
  if (participant_ != nullptr) {
    participant_->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }
}

fdds::Topic* Participant::topic(const char* name) {
  auto it = topics_.find(name);
  if (it == topics_.end()) throw std::runtime_error(std::string("unknown topic ") + name);
  return it->second;
}

fdds::DataWriter* Participant::writer(const char* topic_name, const char* profile,
                                      fdds::DataWriterListener* listener) {
  fdds::DataWriter* w = publisher_->create_datawriter_with_profile(topic(topic_name), profile, listener);
  if (w == nullptr) {
    throw std::runtime_error(std::string("cannot create a writer on ") + topic_name + " with QoS profile '" + profile +
                             "' (is it in the QoS file?)");
  }
  return w;
}

fdds::DataReader* Participant::reader(const char* topic_name, const char* profile, fdds::DataReaderListener* listener,
                                      const fdds::StatusMask& mask) {
  fdds::DataReader* r = subscriber_->create_datareader_with_profile(topic(topic_name), profile, listener, mask);
  if (r == nullptr) {
    throw std::runtime_error(std::string("cannot create a reader on ") + topic_name + " with QoS profile '" + profile +
                             "' (is it in the QoS file?)");
  }
  return r;
}

}  // namespace tribo::dds
