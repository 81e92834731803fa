#pragma once
// The parts of RFC 6455 the live view needs (live_server.hpp speaks the Foxglove protocol over them): the upgrade
// request, the accept key, and the header of a server frame (never masked).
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
// Appends a FIN frame's header (opcode, payload length) to out.
void append_header(std::vector<std::uint8_t>& out, std::uint8_t opcode, std::size_t size);

}  // namespace tribo::monitor_node::websocket
