#pragma once
// The parts of RFC 6455 the live view needs (live_server.hpp speaks the Foxglove protocol over them, and
// tools/live_client.hpp, the bench's client, too): the upgrade request, the accept key, and frame headers.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace tribo::monitor_node::websocket {

enum Opcode : std::uint8_t { kContinuation = 0, kText = 1, kBinary = 2, kClose = 8, kPing = 9, kPong = 10 };

struct Upgrade {
  bool websocket = false;  // a GET with Upgrade: websocket, a key and version 13
  std::string key;         // Sec-WebSocket-Key
  std::string protocol;    // the subprotocol chosen: foxglove.websocket.v1, else foxglove.sdk.v1, else empty
};
// The HTTP request head (without its blank line).
Upgrade parse_upgrade(const std::string& request);
// 4.2.2: base64(SHA-1(key + the protocol's GUID)).
std::string accept_key(const std::string& key);
// 4.1: a client's Sec-WebSocket-Key, the base64 of 16 random bytes; and a client frame's masking key (5.3).
std::string new_key();
void new_mask(std::uint8_t mask[4]);
// Appends a FIN frame's header (opcode, payload length) to out: a server's (never masked) or, with a masking key,
// a client's (5.3: the payload that follows must be XORed with the key; mask_payload does it).
void append_header(std::vector<std::uint8_t>& out, std::uint8_t opcode, std::size_t size,
                   const std::uint8_t* mask = nullptr);
void mask_payload(std::uint8_t* data, std::size_t size, const std::uint8_t mask[4]);

struct FrameHeader {
  bool fin = false, masked = false;
  std::uint8_t opcode = 0;
  std::uint64_t length = 0;  // payload bytes
  std::size_t size = 0;      // header bytes, the masking key included
  std::uint8_t mask[4] = {0, 0, 0, 0};
};
// 5.2: the header at the start of the first `available` bytes; false while they do not hold all of it.
bool read_header(const std::uint8_t* data, std::size_t available, FrameHeader& h);

}  // namespace tribo::monitor_node::websocket
