#include "tribo/drive/transport.hpp"

#include <arpa/inet.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <netdb.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace tribo::drive {

void encode_udp(const CanFrame& f, std::uint8_t (&out)[kUdpFrameBytes]) noexcept {
  out[0] = static_cast<std::uint8_t>(f.id >> 24);
  out[1] = static_cast<std::uint8_t>(f.id >> 16);
  out[2] = static_cast<std::uint8_t>(f.id >> 8);
  out[3] = static_cast<std::uint8_t>(f.id);
  out[4] = f.dlc;
  for (int i = 0; i < 8; ++i) out[5 + i] = f.data[static_cast<std::size_t>(i)];
}

std::optional<CanFrame> decode_udp(const std::uint8_t* d, std::size_t size) noexcept {
  if (size != kUdpFrameBytes) return std::nullopt;
  CanFrame f;
  f.id = (static_cast<std::uint32_t>(d[0]) << 24) | (static_cast<std::uint32_t>(d[1]) << 16) |
         (static_cast<std::uint32_t>(d[2]) << 8) | d[3];
  f.dlc = d[4];
  if (f.id > 0x7FF || f.dlc > 8) return std::nullopt;  // 11-bit identifiers, classic CAN
  for (int i = 0; i < 8; ++i) f.data[static_cast<std::size_t>(i)] = d[5 + i];
  return f;
}

namespace {
bool wait_readable(int fd, int timeout_us) noexcept {
  pollfd p{fd, POLLIN, 0};
  timespec ts{timeout_us / 1000000, static_cast<long>(timeout_us % 1000000) * 1000};
  return ppoll(&p, 1, &ts, nullptr) == 1 && (p.revents & POLLIN);
}

class UdpTransport : public FrameTransport {
 public:
  UdpTransport(int local_port, const std::string& peer) {
    fd_ = socket(AF_INET, SOCK_DGRAM, 0);
    if (fd_ < 0) throw std::runtime_error(std::string("UDP socket: ") + std::strerror(errno));
    sockaddr_in local{};
    local.sin_family = AF_INET;
    local.sin_addr.s_addr = htonl(INADDR_ANY);
    local.sin_port = htons(static_cast<std::uint16_t>(local_port));
    if (bind(fd_, reinterpret_cast<sockaddr*>(&local), sizeof local) != 0) {
      const std::string why = std::strerror(errno);
      close(fd_);
      throw std::runtime_error("cannot bind UDP port " + std::to_string(local_port) + ": " + why +
                               " (drive.local_port: pick a free port)");
    }
    if (!peer.empty()) {
      const auto colon = peer.rfind(':');
      if (colon == std::string::npos) throw std::runtime_error("drive.peer '" + peer + "': expected host:port");
      addrinfo hints{};
      hints.ai_family = AF_INET;
      hints.ai_socktype = SOCK_DGRAM;
      addrinfo* res = nullptr;
      if (getaddrinfo(peer.substr(0, colon).c_str(), peer.substr(colon + 1).c_str(), &hints, &res) != 0 || !res) {
        close(fd_);
        throw std::runtime_error("drive.peer '" + peer + "': cannot resolve");
      }
      std::memcpy(&peer_, res->ai_addr, sizeof peer_);
      freeaddrinfo(res);
      have_peer_ = true;
    }
  }
  ~UdpTransport() override { close(fd_); }

  bool send(const CanFrame& frame) noexcept override {
    if (!have_peer_) return false;
    std::uint8_t buf[kUdpFrameBytes];
    encode_udp(frame, buf);
    return sendto(fd_, buf, sizeof buf, 0, reinterpret_cast<const sockaddr*>(&peer_), sizeof peer_) ==
           static_cast<ssize_t>(sizeof buf);
  }

  bool receive(CanFrame& frame, int timeout_us) noexcept override {
    while (wait_readable(fd_, timeout_us)) {
      std::uint8_t buf[64];
      sockaddr_in from{};
      socklen_t len = sizeof from;
      const ssize_t n = recvfrom(fd_, buf, sizeof buf, 0, reinterpret_cast<sockaddr*>(&from), &len);
      if (n < 0) return false;
      const auto f = decode_udp(buf, static_cast<std::size_t>(n));
      if (!f) {
        ++malformed_;
        timeout_us = 0;  // look for a good one among what is queued, without waiting again
        continue;
      }
      if (!answer_fixed_) {
        peer_ = from;
        have_peer_ = true;
      }
      frame = *f;
      return true;
    }
    return false;
  }

  void answer_sender() { answer_fixed_ = false; }

 private:
  int fd_ = -1;
  sockaddr_in peer_{};
  bool have_peer_ = false;
  bool answer_fixed_ = true;
};

class SocketCanTransport : public FrameTransport {
 public:
  explicit SocketCanTransport(const std::string& interface) {
    fd_ = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (fd_ < 0) {
      throw std::runtime_error(std::string("CAN socket: ") + std::strerror(errno) +
                               " (is the can kernel module loaded? modprobe can_raw)");
    }
    ifreq ifr{};
    std::strncpy(ifr.ifr_name, interface.c_str(), IFNAMSIZ - 1);
    if (ioctl(fd_, SIOCGIFINDEX, &ifr) != 0) {
      close(fd_);
      throw std::runtime_error("no CAN interface '" + interface + "' (ip link show; drive.can_interface)");
    }
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;
    if (bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
      const std::string why = std::strerror(errno);
      close(fd_);
      throw std::runtime_error("cannot bind CAN interface '" + interface + "': " + why);
    }
  }
  ~SocketCanTransport() override { close(fd_); }

  bool send(const CanFrame& f) noexcept override {
    can_frame c{};
    c.can_id = f.id;
    c.can_dlc = f.dlc;
    std::memcpy(c.data, f.data.data(), 8);
    return write(fd_, &c, sizeof c) == static_cast<ssize_t>(sizeof c);
  }

  bool receive(CanFrame& f, int timeout_us) noexcept override {
    while (wait_readable(fd_, timeout_us)) {
      can_frame c{};
      if (read(fd_, &c, sizeof c) != static_cast<ssize_t>(sizeof c)) return false;
      if ((c.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) || c.can_dlc > 8) {
        ++malformed_;  // extended, remote or error frames are not CANopen's
        timeout_us = 0;
        continue;
      }
      f.id = c.can_id & CAN_SFF_MASK;
      f.dlc = c.can_dlc;
      std::memcpy(f.data.data(), c.data, 8);
      return true;
    }
    return false;
  }

 private:
  int fd_ = -1;
};
}  // namespace

std::unique_ptr<FrameTransport> open_udp(int local_port, const std::string& peer) {
  auto t = std::make_unique<UdpTransport>(local_port, peer);
  if (peer.empty()) t->answer_sender();
  return t;
}

std::unique_ptr<FrameTransport> open_socketcan(const std::string& interface) {
  return std::make_unique<SocketCanTransport>(interface);
}

}  // namespace tribo::drive
