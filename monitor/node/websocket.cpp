#include "websocket.hpp"

#include <openssl/evp.h>
#include <openssl/rand.h>

#include <algorithm>
#include <map>
#include <random>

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

namespace {

// OpenSSL's generator, else the C++ one: a WebSocket key and mask need only be unpredictable to a proxy, not secret.
void random_bytes(unsigned char* out, int n) {
  if (RAND_bytes(out, n) == 1) return;
  std::random_device device;
  for (int i = 0; i < n; ++i) out[i] = static_cast<unsigned char>(device());
}

}  // namespace

std::string new_key() {
  unsigned char nonce[16] = {};
  random_bytes(nonce, sizeof nonce);
  unsigned char out[32];
  const int len = EVP_EncodeBlock(out, nonce, sizeof nonce);
  return std::string(reinterpret_cast<const char*>(out), static_cast<std::size_t>(len));
}

void new_mask(std::uint8_t mask[4]) { random_bytes(mask, 4); }

void append_header(std::vector<std::uint8_t>& out, std::uint8_t opcode, std::size_t size, const std::uint8_t* mask) {
  out.push_back(static_cast<std::uint8_t>(0x80 | opcode));  // FIN
  const std::uint8_t masked = mask ? 0x80 : 0x00;
  if (size < 126) {
    out.push_back(static_cast<std::uint8_t>(masked | size));
  } else if (size < 65536) {
    out.push_back(masked | 126);
    out.push_back(static_cast<std::uint8_t>(size >> 8));
    out.push_back(static_cast<std::uint8_t>(size));
  } else {
    out.push_back(masked | 127);
    for (int i = 7; i >= 0; --i) out.push_back(static_cast<std::uint8_t>(static_cast<std::uint64_t>(size) >> (8 * i)));
  }
  if (mask) out.insert(out.end(), mask, mask + 4);
}

void mask_payload(std::uint8_t* data, std::size_t size, const std::uint8_t mask[4]) {
  for (std::size_t i = 0; i < size; ++i) data[i] ^= mask[i % 4];
}

bool read_header(const std::uint8_t* data, std::size_t available, FrameHeader& h) {
  if (available < 2) return false;
  h.fin = (data[0] & 0x80) != 0;
  h.opcode = data[0] & 0x0F;
  h.masked = (data[1] & 0x80) != 0;
  h.length = data[1] & 0x7F;
  h.size = 2;
  if (h.length == 126 || h.length == 127) {
    const std::size_t bytes = h.length == 126 ? 2 : 8;
    if (available < 2 + bytes) return false;
    h.length = 0;
    for (std::size_t i = 0; i < bytes; ++i) h.length = (h.length << 8) | data[2 + i];
    h.size += bytes;
  }
  if (h.masked) {
    if (available < h.size + 4) return false;
    std::copy(data + h.size, data + h.size + 4, h.mask);
    h.size += 4;
  }
  return true;
}

}  // namespace tribo::monitor_node::websocket
