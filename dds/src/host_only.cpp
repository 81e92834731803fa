#include "host_only.hpp"

#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>
#include <ifaddrs.h>
#include <netinet/in.h>

#include <cstring>
#include <memory>

namespace tribo::dds {
namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;

// The participants of this host are found by multicast that never leaves it (time to live 0: the kernel loops it
// back to this host's sockets and sends it out of none of its interfaces) and by unicast on the loopback (Linux's
// has no multicast) at the ports of participant ids 0 .. kHostPeers - 1: every process of the machines on this
// host and domain, their tools, and room to spare. A program of this host with Fast DDS's or another vendor's
// defaults (multicast discovery on its own interface) is found by the first, one that keeps to the loopback by
// the second.
constexpr std::uint32_t kHostPeers = 48;

void keep_on_host(fdds::DomainParticipantQos& qos, int domain_id) {
  namespace transport = eprosima::fastdds::rtps;
  auto& transports = qos.transport().user_transports;
  if (qos.transport().use_builtin_transports) {  // Fast DDS's own: shared memory and UDPv4
    qos.transport().use_builtin_transports = false;
    transports.push_back(std::make_shared<transport::SharedMemTransportDescriptor>());
    transports.push_back(std::make_shared<transport::UDPv4TransportDescriptor>());
  }
  for (auto& t : transports) {
    if (auto udp = std::dynamic_pointer_cast<transport::UDPv4TransportDescriptor>(t)) {
      auto local = std::make_shared<transport::UDPv4TransportDescriptor>(*udp);  // the profile's own stays as it is
      local->TTL = 0;
      local->maxInitialPeersRange = kHostPeers;
      t = local;
    }
  }
  rtps::Locator_t peer;
  peer.kind = LOCATOR_KIND_UDPv4;
  rtps::IPLocator::setIPv4(peer, 127, 0, 0, 1);  // no port: the ports of participant ids 0 .. kHostPeers - 1
  qos.wire_protocol().builtin.initialPeersList.push_back(peer);
  // An initial peer replaces Fast DDS's default one, the discovery multicast group: named again, at its port
  // (RTPS 2.2, 9.6.1.1: PB + DG * domain + d0).
  const auto& ports = qos.wire_protocol().port;
  rtps::Locator_t group;
  group.kind = LOCATOR_KIND_UDPv4;
  rtps::IPLocator::setIPv4(group, 239, 255, 0, 1);
  group.port = ports.portBase + ports.domainIDGain * static_cast<std::uint32_t>(domain_id) + ports.offsetd0;
  qos.wire_protocol().builtin.initialPeersList.push_back(group);
  // Reachable at the loopback as well as at this host's other addresses (Fast DDS announces only the latter when
  // there are any): a program of this host that keeps to the loopback finds a way back. No port: the participant
  // id's (Fast DDS fills them in).
  auto& builtin = qos.wire_protocol().builtin;
  for (const std::uint32_t address : host_addresses()) {
    rtps::Locator_t at;
    at.kind = LOCATOR_KIND_UDPv4;
    std::memcpy(&at.address[12], &address, sizeof address);
    builtin.metatrafficUnicastLocatorList.push_back(at);
    qos.wire_protocol().default_unicast_locator_list.push_back(at);
  }
}

// The IPv4 addresses of this host's interfaces (getifaddrs), to tell another host's participant by its locators.
std::set<std::uint32_t> host_addresses() {
  std::set<std::uint32_t> out;
  ifaddrs* all = nullptr;
  if (getifaddrs(&all) != 0) return out;
  for (const ifaddrs* a = all; a != nullptr; a = a->ifa_next) {
    if (a->ifa_addr != nullptr && a->ifa_addr->sa_family == AF_INET) {
      out.insert(reinterpret_cast<const sockaddr_in*>(a->ifa_addr)->sin_addr.s_addr);
    }
  }
  freeifaddrs(all);
  return out;
}

// Whether a participant's unicast locators name this host: shared memory, the loopback, one of its addresses.
bool on_this_host(const rtps::ParticipantProxyData& p, const std::set<std::uint32_t>& mine) {
  bool any = false;
  for (const auto* list : {&p.metatraffic_locators.unicast, &p.default_locators.unicast}) {
    for (const rtps::Locator_t& l : *list) {
      if (l.kind == LOCATOR_KIND_SHM) return true;
      if (l.kind != LOCATOR_KIND_UDPv4) continue;
      any = true;
      if (l.address[12] == 127) return true;
      std::uint32_t a;
      std::memcpy(&a, &l.address[12], sizeof a);
      if (mine.count(a) != 0) return true;
    }
  }
  return !any;  // no IPv4 locator at all: nothing to judge by
}

std::string unicast_addresses(const rtps::ParticipantProxyData& p) {
  std::string out;
  for (const rtps::Locator_t& l : p.metatraffic_locators.unicast) {
    if (l.kind != LOCATOR_KIND_UDPv4) continue;
    out += (out.empty() ? "" : ", ") + rtps::IPLocator::ip_to_string(l);
  }
  return out.empty() ? "no IPv4 address" : out;
}

}  // namespace tribo::dds
