#pragma once
// run.network = host (common/vocabulary.hpp): a participant's QoS kept to this host, and how a discovered
// participant is told to be of another host. Setup and discovery only (non-RT); Participant uses these.
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/rtps/builtin/data/ParticipantProxyData.h>

#include <cstdint>
#include <set>
#include <string>

namespace tribo::dds {

// Every UDPv4 transport of the QoS sends its multicast with a time to live of 0, so that no announcement leaves
// this host (shared memory stays: it is this host's by nature), and this host's participants are initial peers, by
// that multicast and by unicast on the loopback at the ports of participant ids 0 .. kHostPeers - 1. Another
// host's participant is reached only if it announces itself here first (one on `subnet`): Participant logs it.
void keep_on_host(eprosima::fastdds::dds::DomainParticipantQos& qos, int domain_id);
// The IPv4 addresses of this host's interfaces (getifaddrs), network byte order.
std::set<std::uint32_t> host_addresses();
// Whether a participant's unicast locators name this host: shared memory, the loopback, one of `mine`.
bool on_this_host(const eprosima::fastrtps::rtps::ParticipantProxyData& p, const std::set<std::uint32_t>& mine);
// Its metatraffic unicast IPv4 addresses, for the log.
std::string unicast_addresses(const eprosima::fastrtps::rtps::ParticipantProxyData& p);

}  // namespace tribo::dds
