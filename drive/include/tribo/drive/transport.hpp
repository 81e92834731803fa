#pragma once
// Where CAN frames go: one interface, two transports.
//   UDP: each datagram carries one frame, 13 bytes: COB-ID (u32, big endian), DLC (u8), 8 data bytes. For
//        Ethernet-to-CAN gateways that tunnel frames this way, and for tests (tribo-virtual-drive).
//   SocketCAN: a raw CAN socket on an interface (can0); for real CAN drives. This machine has no CAN kernel
//        module, so that path is compiled and tested at the frame level only.
// send() and receive() are RT-safe (one syscall each, no allocation); construction is set-up and throws
// std::runtime_error with what to fix.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "tribo/drive/canopen.hpp"

namespace tribo::drive {

class FrameTransport {
 public:
  virtual ~FrameTransport() = default;
  // RT-safe. false if the frame could not be sent.
  virtual bool send(const CanFrame& frame) noexcept = 0;
  // RT-safe. Waits up to timeout_us for a frame; false on timeout. A malformed datagram is dropped and counted.
  virtual bool receive(CanFrame& frame, int timeout_us) noexcept = 0;
  std::uint64_t malformed() const noexcept { return malformed_; }

 protected:
  std::uint64_t malformed_ = 0;
};

inline constexpr std::size_t kUdpFrameBytes = 13;
// RT-safe. The UDP datagram of a frame, and back (nullopt for a datagram that is not one valid frame).
void encode_udp(const CanFrame& frame, std::uint8_t (&out)[kUdpFrameBytes]) noexcept;
std::optional<CanFrame> decode_udp(const std::uint8_t* data, std::size_t size) noexcept;

// Binds local_port on all addresses and sends to peer ("host:port"). An empty peer answers whoever sent the
// last datagram (the server side, tribo-virtual-drive).
std::unique_ptr<FrameTransport> open_udp(int local_port, const std::string& peer);
// Opens a raw CAN socket on `interface` (e.g. can0).
std::unique_ptr<FrameTransport> open_socketcan(const std::string& interface);

}  // namespace tribo::drive
