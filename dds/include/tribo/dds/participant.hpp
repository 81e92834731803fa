#pragma once
// A Fast DDS participant with tribo's QoS file loaded and its topic types registered. Setup only: every
// function here may allocate and throws std::runtime_error with a message that says what to fix.
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "tribo.h"
#include "tribo/common/vocabulary.hpp"
#include "tribo/dds/announced.hpp"
#include "tribo/dds/security.hpp"

namespace tribo::dds {

// The QoS file: --qos, else $TRIBO_QOS_FILE, else qos.xml of tribo's data directory (common/data_dir.hpp).
std::string default_qos_file();

// The topic a reader reads: for a reader of one machine (Participant::reader(machine, ...)), the topic filtered.
std::string topic_name(const eprosima::fastdds::dds::DataReader* reader);

class SampleGuard;
class MachineTopics;

// What a participant refused, so far. Each refusal is also logged, with its reason, when it happens.
struct Refusals {
  std::uint64_t participants = 0;  // secure participants: remote ones without DDS-Security or not authenticated
  std::uint64_t endpoints = 0;     // writers and readers on a tribo topic name with another type: DDS never matches them
  std::uint64_t samples = 0;       // samples under a tribo type name that are not of its layout (guarded_type.hpp);
                                   // Fast DDS 2.9 offers such a sample more than once (1.4-2 times measured), and
                                   // each offer counts
  std::uint64_t oversized = 0;     // samples longer than the reader's preallocated payload: Fast DDS drops them and
                                   // logs an error for some (counted from its log, for the whole process)
};

class Participant {
 public:
  // With security enabled the role's artefacts are checked first (check_keys()), so a bad key directory fails
  // with what is wrong rather than Fast DDS's "initialization error".
  // network = host (run.network): the QoS file's UDPv4 transports on the loopback interface only, and discovery
  // also by unicast to the participants of this host; a participant of another host that is seen all the same (a
  // process of this host on `subnet` relays its announcements) is logged and never reached.
  Participant(int domain_id, Network network, const std::string& qos_file, const std::string& name,
              const Security& security = {});
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  // user_data: the writer's USER_DATA QoS, sent with its discovery (a controller's announcement, announced.hpp).
  eprosima::fastdds::dds::DataWriter* writer(const char* topic, const char* profile,
                                             eprosima::fastdds::dds::DataWriterListener* listener = nullptr,
                                             const std::string& user_data = "");
  eprosima::fastdds::dds::DataReader* reader(
      const char* topic, const char* profile, eprosima::fastdds::dds::DataReaderListener* listener = nullptr,
      const eprosima::fastdds::dds::StatusMask& mask = eprosima::fastdds::dds::StatusMask::all());
  // A reader of `machine`'s samples only, on a topic keyed by machine (machine_filter.hpp): another tribo
  // process's writer does not even send it another machine's.
  eprosima::fastdds::dds::DataReader* reader(
      std::uint32_t machine, const char* topic, const char* profile,
      eprosima::fastdds::dds::DataReaderListener* listener = nullptr,
      const eprosima::fastdds::dds::StatusMask& mask = eprosima::fastdds::dds::StatusMask::all());
  // A reader of every machine's samples, for a process that takes those of `machines` machines (a monitor of
  // several): the profile's instance and sample limits are per machine, so they are taken `machines` times.
  eprosima::fastdds::dds::DataReader* reader_of_machines(
      std::size_t machines, const char* topic_name, const char* profile,
      eprosima::fastdds::dds::DataReaderListener* listener = nullptr,
      const eprosima::fastdds::dds::StatusMask& mask = eprosima::fastdds::dds::StatusMask::all()) {
    return make_reader(topic(topic_name), profile, listener, mask, machines);
  }
  eprosima::fastdds::dds::DomainParticipant* raw() { return participant_; }
  // Thread-safe.
  Refusals refusals() const;
  // RT-safe reads: what each remote command writer announced (a plant's inbox asks it about every command).
  const AnnouncedWriters& announced_writers() const;
  // Non-RT, thread-safe. Who a DDS writer is, for the log: "'tribo-controller' (writer GUID 01.0f...)" from
  // discovery, or its id alone if discovery has not named it (yet).
  std::string describe_writer(std::uint64_t writer_id) const;

 private:
  class Watcher;
  eprosima::fastdds::dds::DataReader* make_reader(eprosima::fastdds::dds::TopicDescription* topic, const char* profile,
                                                  eprosima::fastdds::dds::DataReaderListener* listener,
                                                  const eprosima::fastdds::dds::StatusMask& mask,
                                                  std::size_t machines = 1);
  struct Guarded {
    std::string topics;  // the topics of the type ("a and b")
    std::string type_name;
    const SampleGuard* guard;  // part of the type object in types_
    std::uint64_t reported = 0;  // refusals already logged
  };

  eprosima::fastdds::dds::Topic* topic(const char* name);
  void report_refused_samples();  // non-RT: logs the samples refused since the last call

  std::vector<eprosima::fastdds::dds::TypeSupport> types_;  // one per type, alive as long as the participant
  std::unique_ptr<Watcher> watcher_;
  std::vector<Guarded> guarded_;
  std::atomic<bool> done_{false};
  std::thread reporter_;  // logs refused samples every 250 ms

  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  std::map<std::string, eprosima::fastdds::dds::Topic*> topics_;
  std::unique_ptr<MachineTopics> machine_topics_;
};

}  // namespace tribo::dds
