#include "tools/live_client.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <nlohmann/json.hpp>
#include <vector>

#include "monitor/node/websocket.hpp"

namespace tribo::bench {
namespace ws = tribo::monitor_node::websocket;

namespace {

bool send_all(int fd, const std::uint8_t* data, std::size_t size) {
  while (size > 0) {
    const ssize_t n = ::send(fd, data, size, MSG_NOSIGNAL);
    if (n <= 0) return false;
    data += n;
    size -= static_cast<std::size_t>(n);
  }
  return true;
}

// A client frame: masked, as RFC 6455 (5.3) requires of every frame a client sends.
bool send_frame(int fd, std::uint8_t opcode, const std::string& payload) {
  std::uint8_t mask[4];
  ws::new_mask(mask);
  std::vector<std::uint8_t> frame;
  ws::append_header(frame, opcode, payload.size(), mask);
  const std::size_t at = frame.size();
  frame.insert(frame.end(), payload.begin(), payload.end());
  ws::mask_payload(frame.data() + at, payload.size(), mask);
  return send_all(fd, frame.data(), frame.size());
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

// The value of a response header (name in lower case), or "".
std::string header(const std::string& head, const std::string& name) {
  const std::string l = lower(head);
  const auto at = l.find("\r\n" + name + ":");
  if (at == std::string::npos) return "";
  const auto from = head.find_first_not_of(' ', at + name.size() + 3);
  const auto end = head.find("\r\n", from);
  return head.substr(from, end - from);
}

constexpr std::uint64_t kMaxFrameBytes = 64u << 20;  // beyond any frame the live view sends

std::uint32_t u32_le(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | static_cast<std::uint32_t>(p[1]) << 8 |
         static_cast<std::uint32_t>(p[2]) << 16 | static_cast<std::uint32_t>(p[3]) << 24;
}

}  // namespace

LiveClient::LiveClient(int port) : port_(port), thread_([this] { run(); }) {}

LiveClient::~LiveClient() { stop(); }

void LiveClient::stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

LiveClientCounts LiveClient::counts() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return counts_;
}

void LiveClient::run() {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port_));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  while (!stop_) {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    if (fd < 0) {
      std::lock_guard<std::mutex> lock(mutex_);
      counts_.error = std::string("socket: ") + std::strerror(errno);
      return;
    }
    if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0) {
      session(fd);
      ::close(fd);
      return;  // one session: the bench counts what one client saw from connection to close
    }
    ::close(fd);
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

bool LiveClient::session(int fd) {
  auto fail = [&](const std::string& why) {
    std::lock_guard<std::mutex> lock(mutex_);
    counts_.error = why;
    return false;
  };
  const std::string key = ws::new_key();
  const std::string request = "GET / HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port_) +
                              "\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: " + key +
                              "\r\nSec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n";
  if (!send_all(fd, reinterpret_cast<const std::uint8_t*>(request.data()), request.size())) {
    return fail("could not send the upgrade request");
  }
  std::vector<std::uint8_t> in;
  std::string head;
  std::map<std::uint32_t, std::string> subscriptions;  // our subscription id -> topic
  std::uint8_t buffer[65536];
  while (!stop_) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 100) <= 0) continue;
    const ssize_t n = ::recv(fd, buffer, sizeof buffer, 0);
    if (n <= 0) return true;  // the server closed: the run is over
    in.insert(in.end(), buffer, buffer + n);
    if (head.empty()) {
      const std::string text(in.begin(), in.end());
      const auto end = text.find("\r\n\r\n");
      if (end == std::string::npos) continue;
      head = text.substr(0, end + 2);
      in.erase(in.begin(), in.begin() + static_cast<std::ptrdiff_t>(end + 4));
      if (head.rfind("HTTP/1.1 101", 0) != 0) return fail("the server refused the upgrade: " + head.substr(0, 40));
      if (header(head, "sec-websocket-accept") != ws::accept_key(key)) return fail("a wrong Sec-WebSocket-Accept");
      std::lock_guard<std::mutex> lock(mutex_);
      counts_.connected = true;
      counts_.protocol = header(head, "sec-websocket-protocol");
    }
    ws::FrameHeader h;
    while (ws::read_header(in.data(), in.size(), h)) {
      if (h.length > kMaxFrameBytes) return fail("a frame of " + std::to_string(h.length) + " bytes");
      if (in.size() < h.size + h.length) break;
      const std::uint8_t* payload = in.data() + h.size;
      const std::size_t size = static_cast<std::size_t>(h.length);
      std::lock_guard<std::mutex> lock(mutex_);
      if (h.masked || !h.fin) {
        ++counts_.malformed;  // a server's frames are never masked, and this one sends no fragments
      } else if (h.opcode == ws::kText) {
        const auto j = nlohmann::json::parse(payload, payload + size, nullptr, false);
        if (j.is_object() && j.contains("op") && j["op"] == "advertise" && j.contains("channels") &&
            j["channels"].is_array()) {
          nlohmann::json subscribe = {{"op", "subscribe"}, {"subscriptions", nlohmann::json::array()}};
          for (const auto& c : j["channels"]) {
            if (!c.is_object() || !c.contains("id") || !c["id"].is_number_unsigned() || !c.contains("topic") ||
                !c["topic"].is_string()) {
              ++counts_.malformed;  // a channel without an unsigned id and a topic
              continue;
            }
            const auto id = static_cast<std::uint32_t>(100 + subscriptions.size());  // ids of the client's choosing
            subscriptions[id] = c["topic"].get<std::string>();
            subscribe["subscriptions"].push_back({{"id", id}, {"channelId", c["id"]}});
          }
          counts_.channels = subscriptions.size();
          if (!send_frame(fd, ws::kText, subscribe.dump())) return true;
        }
      } else if (h.opcode == ws::kBinary) {
        const auto s = size >= 13 && payload[0] == 0x01 ? subscriptions.find(u32_le(payload + 1)) : subscriptions.end();
        if (s == subscriptions.end()) {
          ++counts_.malformed;
        } else {
          ++counts_.messages;
          counts_.bytes += size - 13;
          ++counts_.per_topic[s->second];
        }
      } else if (h.opcode == ws::kPing) {
        send_frame(fd, ws::kPong, std::string(payload, payload + size));
      } else if (h.opcode == ws::kClose) {
        send_frame(fd, ws::kClose, std::string(payload, payload + std::min<std::size_t>(size, 2)));
        return true;
      }
      in.erase(in.begin(), in.begin() + static_cast<std::ptrdiff_t>(h.size + size));
    }
  }
  send_frame(fd, ws::kClose, std::string("\x03\xE8", 2));  // 1000: normal closure
  return false;
}

}  // namespace tribo::bench
