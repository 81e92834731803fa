#include "websocket.hpp"

#include <openssl/evp.h>

#include <algorithm>
#include <map>

namespace tribo::monitor_node::websocket {
namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t"), e = s.find_last_not_of(" \t\r");
  return b == std::string::npos ? "" : s.substr(b, e - b + 1);
}

}  // namespace

Upgrade parse_upgrade(const std::string& request) {
  std::map<std::string, std::string> headers;
  std::size_t at = request.find("\r\n");
  const std::string first = request.substr(0, at);
  while (at != std::string::npos && at < request.size()) {
    const std::size_t next = request.find("\r\n", at + 2);
    const std::string line = request.substr(at + 2, next == std::string::npos ? std::string::npos : next - at - 2);
    const auto colon = line.find(':');
    if (colon != std::string::npos) headers[lower(trim(line.substr(0, colon)))] = trim(line.substr(colon + 1));
    at = next;
  }
  Upgrade u;
  const std::string offered = headers["sec-websocket-protocol"];
  for (std::size_t from = 0; from <= offered.size();) {
    const std::size_t comma = offered.find(',', from);
    const std::string p = trim(offered.substr(from, comma == std::string::npos ? std::string::npos : comma - from));
    if (p == "foxglove.websocket.v1" || (p == "foxglove.sdk.v1" && u.protocol.empty())) u.protocol = p;
    if (comma == std::string::npos) break;
    from = comma + 1;
  }
  u.key = headers["sec-websocket-key"];
  u.websocket = first.rfind("GET ", 0) == 0 && lower(headers["upgrade"]) == "websocket" && !u.key.empty() &&
                headers["sec-websocket-version"] == "13";
  return u;
}

std::string accept_key(const std::string& key) {
  const std::string text = key + "258EAFA5-E914-47DA-95CA-C5AB0DC85B11";
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  if (EVP_Digest(text.data(), text.size(), digest, &n, EVP_sha1(), nullptr) != 1) return "";
  unsigned char out[64];
  const int len = EVP_EncodeBlock(out, digest, static_cast<int>(n));
  return std::string(reinterpret_cast<const char*>(out), static_cast<std::size_t>(len));
}

void append_header(std::vector<std::uint8_t>& out, std::uint8_t opcode, std::size_t size) {
  out.push_back(static_cast<std::uint8_t>(0x80 | opcode));  // FIN; server frames are never masked
  if (size < 126) {
    out.push_back(static_cast<std::uint8_t>(size));
  } else if (size < 65536) {
    out.push_back(126);
    out.push_back(static_cast<std::uint8_t>(size >> 8));
    out.push_back(static_cast<std::uint8_t>(size));
  } else {
    out.push_back(127);
    for (int i = 7; i >= 0; --i) out.push_back(static_cast<std::uint8_t>(static_cast<std::uint64_t>(size) >> (8 * i)));
  }
}

}  // namespace tribo::monitor_node::websocket
