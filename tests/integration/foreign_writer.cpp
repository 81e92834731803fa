// tribo-test-foreign: a writer of a type that is not tribo's on tribo/machine_command, for the wrong-type test.
//   --mode other-name  tribo_test::ForeignCommand under its own type name
//   --mode short       tribo_test::ShortCommand registered as tribo::msg::MachineCommand (fewer bytes)
//   --mode bad-bool    tribo_test::BadBoolCommand registered as tribo::msg::MachineCommand (its layout, enable = 2)
//   --mode long        tribo_test::LongCommand registered as tribo::msg::MachineCommand (more bytes)
// It writes 300 N every millisecond for --duration seconds with tribo's command QoS and an ownership strength
// above the controller's (--strength), so a plant that took its samples would apply them. It uses Fast DDS
// directly (tribo's Participant would register tribo's own types), and logs when it wrote. Test code only.
#include <CLI/CLI.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <chrono>
#include <cstdio>
#include <string>
#include <thread>

#include "foreignPubSubTypes.h"
#include "tribo/common/rt.hpp"
#include "tribo/dds/participant.hpp"
#include "tribo/dds/topics.hpp"

namespace fdds = eprosima::fastdds::dds;

namespace {
// Returns the number of samples written.
template <class T>
long write_for(fdds::DataWriter* writer, double duration_s, T sample) {
  sample.machine(0);  // tribo-plant-sim's default (run.machine)
  long n = 0;
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(duration_s);
  while (std::chrono::steady_clock::now() < end) {
    n += writer->write(&sample) ? 1 : 0;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return n;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tribo-test-foreign: another type on tribo's command topic, for the wrong-type test"};
  std::string mode, qos_file = tribo::dds::default_qos_file();
  int domain = 17, strength = 1000;  // tribo's default domain (run.domain_id)
  double duration_s = 2.0;
  app.add_option("--mode", mode, "other-name | short | bad-bool | long")->required()->check(
      CLI::IsMember({"other-name", "short", "bad-bool", "long"}));
  app.add_option("--domain", domain, "DDS domain");
  app.add_option("--duration", duration_s, "seconds to write");
  app.add_option("--strength", strength, "ownership strength");
  app.add_option("--qos", qos_file, "tribo's QoS file (its command writer profile is used)");
  CLI11_PARSE(app, argc, argv);

  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos pqos;
  if (factory->load_XML_profiles_file(qos_file) != ReturnCode_t::RETCODE_OK ||
      factory->get_participant_qos_from_profile(tribo::dds::kParticipantProfile, pqos) != ReturnCode_t::RETCODE_OK) {
    std::fprintf(stderr, "[foreign] cannot load %s\n", qos_file.c_str());
    return 1;
  }
  pqos.name("tribo-test-foreign");
  fdds::DomainParticipant* participant = factory->create_participant(static_cast<fdds::DomainId_t>(domain), pqos);
  if (participant == nullptr) return 1;
  fdds::TopicDataType* made = nullptr;
  if (mode == "other-name") made = new tribo_test::ForeignCommandPubSubType();
  if (mode == "short") made = new tribo_test::ShortCommandPubSubType();
  if (mode == "bad-bool") made = new tribo_test::BadBoolCommandPubSubType();
  if (mode == "long") made = new tribo_test::LongCommandPubSubType();
  fdds::TypeSupport type(made);
  const std::string type_name = mode == "other-name" ? type.get_type_name() : "tribo::msg::MachineCommand";
  type.register_type(participant, type_name);
  fdds::Topic* topic = participant->create_topic(tribo::dds::kMachineCommandTopic, type_name, fdds::TOPIC_QOS_DEFAULT);
  fdds::Publisher* publisher = participant->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  fdds::DataWriterQos wqos;
  if (topic == nullptr || publisher == nullptr ||
      publisher->get_datawriter_qos_from_profile(tribo::dds::kCommandWriterProfile, wqos) != ReturnCode_t::RETCODE_OK) {
    std::fprintf(stderr, "[foreign] cannot create the topic or find the command writer profile\n");
    return 1;
  }
  wqos.ownership_strength().value = static_cast<std::uint32_t>(strength);
  fdds::DataWriter* writer = publisher->create_datawriter(topic, wqos);
  if (writer == nullptr) return 1;

  const std::int64_t from = tribo::now_ns();
  long written = 0;
  // 300 N on one axis (the plant-sim's default machine), enabled.
  tribo_test::OctetAxis axis;
  axis.force_n(300.0);
  axis.enable(1);
  if (mode == "other-name" || mode == "short") {
    tribo_test::ForeignCommand foreign;
    tribo_test::ShortCommand short_command;
    foreign.force_n(300.0);
    short_command.force_n(300.0);
    written = mode == "short" ? write_for(writer, duration_s, short_command) : write_for(writer, duration_s, foreign);
  }
  if (mode == "bad-bool") {
    tribo_test::BadBoolCommand c;
    c.seq(1000000);
    axis.enable(2);
    c.axes().push_back(axis);
    written = write_for(writer, duration_s, c);
  }
  if (mode == "long") {
    tribo_test::LongCommand c;
    c.seq(1000000);
    c.axes().push_back(axis);
    written = write_for(writer, duration_s, c);
  }
  std::fprintf(stderr, "[foreign] %s as '%s': wrote %ld samples from %lld to %lld ns\n", mode.c_str(),
               type_name.c_str(), written, static_cast<long long>(from), static_cast<long long>(tribo::now_ns()));
  participant->delete_contained_entities();
  factory->delete_participant(participant);
  return 0;
}
