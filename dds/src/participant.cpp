#include "tribo/dds/participant.hpp"

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <regex>
#include <set>
#include <sstream>
#include <stdexcept>

#include "tribo/common/data_dir.hpp"
#include "tribo/common/rt.hpp"
#include "host_only.hpp"
#include "fastdds_log.hpp"
#include "machine_filter.hpp"
#include "tribo/dds/guarded_type.hpp"
#include "tribo/dds/topics.hpp"
#include "tribo/dds/writer_id.hpp"
#include "triboPubSubTypes.h"

namespace tribo::dds {
namespace fdds = eprosima::fastdds::dds;

std::string default_qos_file() {
  if (const char* env = std::getenv("TRIBO_QOS_FILE")) return env;
  return tribo::data_file("qos.xml").string();
}

namespace {
namespace rtps = eprosima::fastrtps::rtps;

struct TopicType {
  const char* topic;
  fdds::TopicDataType* (*make)();
  SampleGuard* (*guard)(fdds::TopicDataType*);
};
template <class T, class PubSub>
constexpr TopicType guarded(const char* topic) {
  return {topic, [] { return static_cast<fdds::TopicDataType*>(new GuardedType<T, PubSub>()); },
          [](fdds::TopicDataType* t) { return static_cast<SampleGuard*>(static_cast<GuardedType<T, PubSub>*>(t)); }};
}
const TopicType kTopicTypes[] = {
    guarded<msg::MachineState, msg::MachineStatePubSubType>(kMachineStateTopic),
    guarded<msg::MachineCommand, msg::MachineCommandPubSubType>(kMachineCommandTopic),
    guarded<msg::ControllerStatusBatch, msg::ControllerStatusBatchPubSubType>(kControllerStatusTopic),
    guarded<msg::FrictionProfile, msg::FrictionProfilePubSubType>(kFrictionProfileTopic),
    guarded<msg::ControllerConfig, msg::ControllerConfigPubSubType>(kControllerConfigTopic),
    guarded<msg::OperatorRequest, msg::OperatorRequestPubSubType>(kOperatorRequestTopic),
    guarded<msg::ControllerConfig, msg::ControllerConfigPubSubType>(kConfigRequestTopic),
};

template <class T>
std::string text(const T& value) {
  std::ostringstream out;
  out << value;
  return out.str();
}
}  // namespace

// Non-RT: Fast DDS's discovery threads. Says who was refused and why: DDS itself drops a participant without
// security, and never matches an endpoint of another type, without a word.
class Participant::Watcher : public fdds::DomainParticipantListener {
 public:
  Watcher(bool secure, Network network, std::map<std::string, std::string> topic_types)
      : secure_(secure), network_(network), topic_types_(std::move(topic_types)) {
    if (network_ == Network::host) host_addresses_ = host_addresses();
  }

  void on_participant_discovery(fdds::DomainParticipant*, rtps::ParticipantDiscoveryInfo&& info) override {
    if (info.status != rtps::ParticipantDiscoveryInfo::DISCOVERED_PARTICIPANT) return;
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      names_[info.info.m_guid.guidPrefix] = info.info.m_participantName.to_string();
    }
    if (network_ == Network::host && !on_this_host(info.info, host_addresses_)) {
      // Its announcements reached this host (it is on `subnet`); Fast DDS 2.9 cannot ignore it, so its command
      // writers count as strangers: a plant never obeys them.
      {
        const std::lock_guard<std::mutex> lock(mutex_);
        other_hosts_.insert(info.info.m_guid.guidPrefix);
      }
      spdlog::warn("participant '{}' ({}) of another host ({}) announced itself on this DDS domain; run.network = host "
                   "keeps this machine to this host, so its commands are a stranger's (set run.network = subnet on "
                   "every process of a loop that spans hosts)",
                   info.info.m_participantName.c_str(), text(info.info.m_guid.guidPrefix), unicast_addresses(info.info));
    }
#if HAVE_SECURITY  // Fast DDS built with security (Debian's is); the identity token exists only then
    if (secure_ && info.info.identity_token_.class_id().empty() && first_refusal(info.info.m_guid)) {
      spdlog::warn("refused participant '{}' ({}): it does not use DDS-Security and this domain admits only "
                   "authenticated participants ({} refused)",
                   info.info.m_participantName.c_str(), text(info.info.m_guid.guidPrefix), participants.load());
    }
#endif
  }

#if HAVE_SECURITY
  // Also called for a participant without security, and again at every handshake a refused one retries.
  void onParticipantAuthentication(fdds::DomainParticipant*, rtps::ParticipantAuthenticationInfo&& info) override {
    if (info.status != rtps::ParticipantAuthenticationInfo::UNAUTHORIZED_PARTICIPANT || !first_refusal(info.guid)) {
      return;
    }
    spdlog::warn("refused participant {}: it failed authentication (Fast DDS's SECURITY warning says why) ({} "
                 "refused)", text(info.guid.guidPrefix), participants.load());
  }
#endif

  void on_publisher_discovery(fdds::DomainParticipant*, rtps::WriterDiscoveryInfo&& info) override {
    if (info.status == rtps::WriterDiscoveryInfo::DISCOVERED_WRITER) {
      const rtps::GUID_t guid = info.info.guid();
      const std::lock_guard<std::mutex> lock(mutex_);
      writers_[writer_id(fdds::InstanceHandle_t(guid))] = guid;
    }
    // Who a command writer says it is, before its first command can be applied (and again if its QoS changes).
    if ((info.status == rtps::WriterDiscoveryInfo::DISCOVERED_WRITER ||
         info.status == rtps::WriterDiscoveryInfo::CHANGED_QOS_WRITER) &&
        info.info.topicName() == kMachineCommandTopic) {
      const std::vector<rtps::octet>& data = info.info.m_qos.m_userData.data_vec();
      bool other_host = false;
      {
        const std::lock_guard<std::mutex> lock(mutex_);
        other_host = other_hosts_.count(info.info.guid().guidPrefix) != 0;
      }
      announced.note(writer_id(fdds::InstanceHandle_t(info.info.guid())),
                     other_host ? -1 : announced_machine(std::string(data.begin(), data.end())));
    }
    if (info.status == rtps::WriterDiscoveryInfo::REMOVED_WRITER && info.info.topicName() == kMachineCommandTopic) {
      announced.forget(writer_id(fdds::InstanceHandle_t(info.info.guid())));
    }
    if (info.status == rtps::WriterDiscoveryInfo::DISCOVERED_WRITER) {
      check("writer", info.info.topicName().c_str(), info.info.typeName().c_str(), info.info.guid());
    }
  }

  void on_subscriber_discovery(fdds::DomainParticipant*, rtps::ReaderDiscoveryInfo&& info) override {
    if (info.status == rtps::ReaderDiscoveryInfo::DISCOVERED_READER) {
      check("reader", info.info.topicName().c_str(), info.info.typeName().c_str(), info.info.guid());
    }
  }

  AnnouncedWriters announced;                  // the command writers' announcements
  std::atomic<std::uint64_t> participants{0};  // distinct ones
  std::atomic<std::uint64_t> endpoints{0};

  // The writer's GUID and its participant's name, if discovery has seen them.
  bool lookup(std::uint64_t id, std::string& participant_name, std::string& guid) {
    const std::lock_guard<std::mutex> lock(mutex_);
    const auto w = writers_.find(id);
    if (w == writers_.end()) return false;
    guid = text(w->second);
    const auto n = names_.find(w->second.guidPrefix);
    participant_name = n == names_.end() ? std::string("?") : n->second;
    return true;
  }

 private:
  // Counts a remote participant the first time it is refused.
  bool first_refusal(const rtps::GUID_t& guid) {
    const std::lock_guard<std::mutex> lock(mutex_);
    if (!refused_.insert(guid.guidPrefix).second) return false;
    participants.fetch_add(1);
    return true;
  }

  void check(const char* what, const std::string& topic, const std::string& type, const rtps::GUID_t& guid) {
    const auto it = topic_types_.find(topic);
    if (it == topic_types_.end() || it->second == type) return;
    spdlog::warn("refused a {} on {} ({}): its type is '{}', the topic carries '{}', so DDS does not match it ({} "
                 "refused)", what, topic, text(guid), type, it->second, ++endpoints);
  }

  bool secure_;
  Network network_;
  std::set<std::uint32_t> host_addresses_;  // network = host: this host's IPv4 addresses (network byte order)
  std::map<std::string, std::string> topic_types_;  // tribo's topics and their type names
  std::mutex mutex_;
  std::set<rtps::GuidPrefix_t> refused_;
  std::map<rtps::GuidPrefix_t, std::string> names_;  // remote participants' names
  std::set<rtps::GuidPrefix_t> other_hosts_;          // network = host: the participants of other hosts seen
  std::map<std::uint64_t, rtps::GUID_t> writers_;     // remote writers by writer_id()
};

Participant::Participant(int domain_id, Network network, const std::string& qos_file, const std::string& name,
                         const Security& security) {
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
  spdlog::info("DDS domain {} on {}, QoS profiles from {}", domain_id,
               network == Network::host ? "this host only (run.network = host)" : "the network (run.network = subnet)",
               qos_file);
  qos.name(name);
  if (network == Network::host) keep_on_host(qos, domain_id);
  static std::once_flag log_installed;
  std::call_once(log_installed, [] {
    fdds::Log::ClearConsumers();
    fdds::Log::RegisterConsumer(std::make_unique<FastDdsLog>());
  });
  if (security.enabled()) {
    check_keys(security);
    apply_security(security, qos);
    // Fast DDS reports a participant that fails authentication with a warning only: show warnings, but not the
    // crypto plugin's, which warns "No key material yet" for every sample until the keys are exchanged (19 852
    // times in a 5 s run).
    fdds::Log::SetVerbosity(fdds::Log::Kind::Warning);
    fdds::Log::SetCategoryFilter(std::regex("^(?!SECURITY_CRYPTO).*"));
  }
  // The types first: the watcher, which is the participant's listener from its creation on, needs their names.
  // One type object per type, kept for the participant's life (its guard counts refusals): two topics of one type
  // (ControllerConfig: the configuration and its requests) share it. (A second object of the same name was never
  // registered, died with the constructor, and the reporter read its freed counter: "refused 94519119236512 times
  // on tribo/controller_config_request", found in a soak's log, 2026-12-22.)
  std::map<std::string, std::string> topic_types;
  for (const auto& t : kTopicTypes) {
    fdds::TopicDataType* made = t.make();
    const std::string name = made->getName();
    topic_types[t.topic] = name;
    auto same = std::find_if(guarded_.begin(), guarded_.end(), [&](const Guarded& g) { return g.type_name == name; });
    if (same != guarded_.end()) {
      same->topics += std::string(" and ") + t.topic;
      delete made;
      continue;
    }
    types_.emplace_back(made);
    guarded_.push_back({t.topic, name, t.guard(made)});
  }
  watcher_ = std::make_unique<Watcher>(security.enabled(), network, topic_types);
  participant_ = factory->create_participant(static_cast<fdds::DomainId_t>(domain_id), qos, watcher_.get(),
                                             fdds::StatusMask::none());
  if (participant_ == nullptr) {
    throw std::runtime_error("cannot create the DDS participant on domain " + std::to_string(domain_id) +
                             (security.enabled() ? " with security (role " + security.role + ", keys in " +
                                                       security.dir + "): see Fast DDS's messages above"
                                                 : std::string()));
  }
  for (fdds::TypeSupport& type : types_) {
    if (type.register_type(participant_) != ReturnCode_t::RETCODE_OK) {
      throw std::runtime_error("cannot register the type " + type.get_type_name());
    }
  }
  machine_topics_ = std::make_unique<MachineTopics>(participant_);
  for (const auto& t : kTopicTypes) {
    fdds::Topic* topic = participant_->create_topic(t.topic, topic_types[t.topic], fdds::TOPIC_QOS_DEFAULT);
    if (topic == nullptr) throw std::runtime_error(std::string("cannot create topic ") + t.topic);
    topics_[t.topic] = topic;
  }
  publisher_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (publisher_ == nullptr || subscriber_ == nullptr) throw std::runtime_error("cannot create publisher/subscriber");
  reporter_ = std::thread([this] {
    make_thread_normal();
    while (!done_.load(std::memory_order_relaxed)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
      report_refused_samples();
    }
  });
}

void Participant::report_refused_samples() {
  for (auto& g : guarded_) {
    const std::uint64_t n = g.guard->refused();
    if (n == g.reported) continue;
    spdlog::warn("refused {} times on {} ({} in all): a sample that is not a {} (not the length its contents "
                 "serialize to, a sequence beyond its bound, or not deserializable); dropped",
                 n - g.reported, g.topics, n, g.type_name);
    g.reported = n;
  }
}

std::string Participant::describe_writer(std::uint64_t id) const {
  if (id == 0) return "no writer";
  std::string name, guid;
  if (watcher_ && watcher_->lookup(id, name, guid)) return "'" + name + "' (writer " + guid + ")";
  char hex[32];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(id));
  return std::string("writer id ") + hex + " (not yet named by discovery)";
}

Refusals Participant::refusals() const {
  Refusals r;
  if (watcher_) {
    r.participants = watcher_->participants.load(std::memory_order_relaxed);
    r.endpoints = watcher_->endpoints.load(std::memory_order_relaxed);
  }
  for (const auto& g : guarded_) r.samples += g.guard->refused();
  r.oversized = fastdds_oversized_samples();
  return r;
}

Participant::~Participant() {
  done_.store(true, std::memory_order_relaxed);
  if (reporter_.joinable()) {
    reporter_.join();
    report_refused_samples();
  }
  const Refusals r = refusals();
  if (r.participants + r.endpoints + r.samples + r.oversized > 0) {
    spdlog::warn("refused in all: {} participants, {} endpoints of another type, {} samples not of tribo's types "
                 "({} of them longer than the type, dropped by Fast DDS; a sample offered twice counts twice)",
                 r.participants, r.endpoints, r.samples + r.oversized, r.oversized);
  }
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

const AnnouncedWriters& Participant::announced_writers() const { return watcher_->announced; }

fdds::DataWriter* Participant::writer(const char* topic_name, const char* profile,
                                      fdds::DataWriterListener* listener, const std::string& user_data) {
  fdds::DataWriter* w = nullptr;
  fdds::DataWriterQos qos;
  if (publisher_->get_datawriter_qos_from_profile(profile, qos) == ReturnCode_t::RETCODE_OK) {
    // The announcement in the profile's QoS, so that discovery carries it from the first announcement.
    if (!user_data.empty()) {
      qos.user_data().data_vec(std::vector<eprosima::fastrtps::rtps::octet>(user_data.begin(), user_data.end()));
    }
    // A sample of a small history (the 1 kHz topics') gets its list of the readers whose machine filter refused it
    // (machine_filter.hpp) allocated with the sample, not in the cycle's write: Fast DDS grows it, one reader at a
    // time, from nothing, the first time a reader of another machine refuses that sample (1-3 allocations in the
    // cycle of each process of a two-machine run).
    if (qos.resource_limits().max_samples > 0 && qos.resource_limits().max_samples <= 64) {
      qos.writer_resource_limits().reader_filters_allocation =
          eprosima::fastrtps::ResourceLimitedContainerConfig::fixed_size_configuration(32);
    }
    // A reliable keep-all writer (the status records) leaves the filtering to the readers. In Fast DDS 2.9 a
    // reliable reader whose filter refuses every sample (another machine's monitor) never acknowledges them: the
    // writer sends its periodic heartbeat only while some reader has a sample it wanted unacknowledged, so that
    // reader never learns of the gap, and the history keeps every sample it wrote (measured: the controller grew
    // 2.8 MB/s with a second machine's monitor on the domain, for as long as it ran).
    if (qos.reliability().kind == fdds::RELIABLE_RELIABILITY_QOS && qos.history().kind == fdds::KEEP_ALL_HISTORY_QOS) {
      qos.writer_resource_limits().reader_filters_allocation =
          eprosima::fastrtps::ResourceLimitedContainerConfig::fixed_size_configuration(0);
    }
    w = publisher_->create_datawriter(topic(topic_name), qos, listener);
  }
  if (w == nullptr) {
    throw std::runtime_error(std::string("cannot create a writer on ") + topic_name + " with QoS profile '" + profile +
                             "' (is it in the QoS file?)");
  }
  return w;
}

fdds::DataReader* Participant::reader(const char* topic_name, const char* profile, fdds::DataReaderListener* listener,
                                      const fdds::StatusMask& mask) {
  return make_reader(topic(topic_name), profile, listener, mask);
}

fdds::DataReader* Participant::reader(std::uint32_t machine, const char* topic_name, const char* profile,
                                      fdds::DataReaderListener* listener, const fdds::StatusMask& mask) {
  return make_reader(machine_topics_->of(topic(topic_name), machine), profile, listener, mask);
}

fdds::DataReader* Participant::make_reader(fdds::TopicDescription* t, const char* profile,
                                           fdds::DataReaderListener* listener, const fdds::StatusMask& mask,
                                           std::size_t machines) {
  fdds::DataReader* r = nullptr;
  fdds::DataReaderQos qos;
  if (machines <= 1) {
    r = subscriber_->create_datareader_with_profile(t, profile, listener, mask);
  } else if (subscriber_->get_datareader_qos_from_profile(profile, qos) == ReturnCode_t::RETCODE_OK) {
    auto& limits = qos.resource_limits();
    const auto times = static_cast<std::int32_t>(machines);
    if (limits.max_instances > 0) limits.max_instances *= times;
    if (limits.max_samples > 0) limits.max_samples *= times;
    r = subscriber_->create_datareader(t, qos, listener, mask);
  }
  if (r == nullptr) {
    throw std::runtime_error("cannot create a reader on " + t->get_name() + " with QoS profile '" + profile +
                             "' (is it in the QoS file?)");
  }
  return r;
}

}  // namespace tribo::dds
