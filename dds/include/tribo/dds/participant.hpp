#pragma once
// A Fast DDS participant with tribo's QoS file loaded and its topic types registered. Setup only: every
// function here may allocate and throws std::runtime_error with a message that says what to fix.
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>

#include <map>
#include <string>

#include "tribo.h"
#include "tribo/dds/security.hpp"

namespace tribo::dds {

// The QoS file: --qos, else $TRIBO_QOS_FILE, else the build tree's config/qos.xml.
std::string default_qos_file();

class Participant {
 public:
  // With security enabled the role's artefacts are checked first (check_keys()), so a bad key directory fails
  // with what is wrong rather than Fast DDS's "initialization error".
  Participant(int domain_id, const std::string& qos_file, const std::string& name, const Security& security = {});
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  eprosima::fastdds::dds::DataWriter* writer(const char* topic, const char* profile,
                                             eprosima::fastdds::dds::DataWriterListener* listener = nullptr);
  eprosima::fastdds::dds::DataReader* reader(
      const char* topic, const char* profile, eprosima::fastdds::dds::DataReaderListener* listener = nullptr,
      const eprosima::fastdds::dds::StatusMask& mask = eprosima::fastdds::dds::StatusMask::all());
  eprosima::fastdds::dds::DomainParticipant* raw() { return participant_; }

 private:
  eprosima::fastdds::dds::Topic* topic(const char* name);

  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  std::map<std::string, eprosima::fastdds::dds::Topic*> topics_;
};

}  // namespace tribo::dds
