// promote_threads() (common/rt.hpp) on a real Fast DDS participant on the loopback: the thread of a flow
// controller stays SCHED_OTHER (Fast DDS 2.9's FlowControllerImpl::run spins while a writer removes a sample; at
// SCHED_FIFO it starved that writer on its CPU), while the receive threads, the event thread and the caller get
// SCHED_FIFO. The flow controller's thread is found as the one thread a writer on a flow controller of its own
// starts, not by the rule promote_threads() applies.
#include <dirent.h>
#include <sched.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/rtps/flowcontrol/FlowControllerDescriptor.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fstream>
#include <gtest/gtest.h>
#include <memory>
#include <set>
#include <string>

#include "tribo/common/rt.hpp"
#include "triboPubSubTypes.h"

namespace {
namespace fdds = eprosima::fastdds::dds;

std::set<pid_t> threads() {
  std::set<pid_t> tids;
  if (DIR* d = opendir("/proc/self/task")) {
    while (const dirent* e = readdir(d)) {
      if (e->d_name[0] != '.') tids.insert(static_cast<pid_t>(std::atoi(e->d_name)));
    }
    closedir(d);
  }
  return tids;
}

std::set<pid_t> minus(const std::set<pid_t>& a, const std::set<pid_t>& b) {
  std::set<pid_t> out;
  std::set_difference(a.begin(), a.end(), b.begin(), b.end(), std::inserter(out, out.end()));
  return out;
}

// The system call a thread sleeps in (/proc/<tid>/syscall's first field; -2 while it runs).
long syscall_of(pid_t tid) {
  std::ifstream in("/proc/self/task/" + std::to_string(tid) + "/syscall");
  std::string first;
  in >> first;
  return first == "running" ? -2 : std::strtol(first.c_str(), nullptr, 10);
}

bool is_fifo(pid_t tid) { return sched_getscheduler(tid) == SCHED_FIFO; }
}  // namespace

TEST(RealtimeThreads, AFlowControllersThreadStaysNormalWhileTheReceiveThreadsAndTheCallerArePromoted) {
  tribo::RtRequest rt;
  rt.fifo_priority = 10;
  rt.lock_memory = false;
  sched_param probe{};
  probe.sched_priority = rt.fifo_priority;
  if (sched_setscheduler(0, SCHED_FIFO, &probe) != 0) GTEST_SKIP() << "SCHED_FIFO refused (needs root or CAP_SYS_NICE)";
  probe.sched_priority = 0;
  sched_setscheduler(0, SCHED_OTHER, &probe);

  const std::set<pid_t> before = threads();
  fdds::DomainParticipantQos qos = fdds::PARTICIPANT_QOS_DEFAULT;
  auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
  udp->interfaceWhiteList.push_back("127.0.0.1");
  qos.transport().use_builtin_transports = false;
  qos.transport().user_transports.push_back(udp);
  auto flow = std::make_shared<eprosima::fastdds::rtps::FlowControllerDescriptor>();
  flow->name = "tribo_test_flow";
  qos.flow_controllers().push_back(flow);
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipant* participant = factory->create_participant(150 + ::getpid() % 50, qos);
  ASSERT_NE(participant, nullptr);
  const std::set<pid_t> with_participant = threads();

  fdds::TypeSupport type(new tribo::msg::ControllerStatusBatchPubSubType());
  ASSERT_EQ(type.register_type(participant), ReturnCode_t::RETCODE_OK);
  fdds::Topic* topic = participant->create_topic("tribo_test_status", type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  fdds::Publisher* publisher = participant->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  fdds::DataWriterQos wqos = fdds::DATAWRITER_QOS_DEFAULT;
  wqos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  wqos.publish_mode().kind = fdds::ASYNCHRONOUS_PUBLISH_MODE;
  wqos.publish_mode().flow_controller_name = flow->name;
  fdds::DataWriter* writer = publisher->create_datawriter(topic, wqos);
  ASSERT_NE(writer, nullptr);
  const std::set<pid_t> flow_threads = minus(threads(), with_participant);
  ASSERT_EQ(flow_threads.size(), 1U) << "a writer on a flow controller of its own starts that controller's thread";

  std::set<pid_t> receivers;
  for (pid_t tid : minus(with_participant, before)) {
    if (syscall_of(tid) == SYS_recvfrom) receivers.insert(tid);
  }
  ASSERT_FALSE(receivers.empty()) << "the participant's UDP receive threads sleep in recvfrom";

  tribo::RtOutcome outcome;
  tribo::promote_threads(rt, outcome);
  const pid_t flow_thread = *flow_threads.begin();
  EXPECT_FALSE(is_fifo(flow_thread)) << "the flow controller's thread " << flow_thread << " was promoted";
  for (pid_t tid : receivers) EXPECT_TRUE(is_fifo(tid)) << "receive thread " << tid << " was not promoted";
  EXPECT_TRUE(is_fifo(static_cast<pid_t>(syscall(SYS_gettid))));
  EXPECT_TRUE(outcome.fifo);

  tribo::demote_threads();
  publisher->delete_datawriter(writer);
  participant->delete_publisher(publisher);
  participant->delete_topic(topic);
  factory->delete_participant(participant);
}
