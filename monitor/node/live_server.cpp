#include "live_server.hpp"

#include "websocket.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cerrno>
#include <cstring>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace tribo::monitor_node {
namespace {

constexpr std::size_t kMaxRequestBytes = 1u << 20;  // a client's frame or handshake beyond this is garbage
constexpr int kLoggedPerClient = 10;                // bad requests logged per client (all are counted)

using namespace websocket;

void set_nonblocking(int fd) { fcntl(fd, F_SETFL, fcntl(fd, F_GETFL, 0) | O_NONBLOCK); }

}  // namespace

struct LiveServer::Client {
  int fd = -1;
  std::string peer;
  std::string in;                 // bytes received, not yet parsed
  std::vector<std::uint8_t> out;  // bytes to send; [sent, size) still to go
  std::size_t sent = 0;
  bool upgraded = false;
  bool closing = false;           // close frame sent or connection broken: drop once flushed
  std::string fragments;          // a fragmented message so far
  std::uint8_t fragment_opcode = 0;
  std::map<std::uint32_t, std::uint16_t> subscriptions;  // subscription id -> channel id
  std::uint64_t dropped = 0;
  int logged = 0;
  std::size_t pending() const { return out.size() - sent; }
};

LiveServer::LiveServer(int port, bool loopback_only, std::vector<LiveChannel> channels, const char* schema_text)
    : port_(port), channels_(std::move(channels)) {
  listen_fd_ = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (listen_fd_ < 0) throw std::runtime_error(std::string("live view: socket: ") + std::strerror(errno));
  const int yes = 1;
  setsockopt(listen_fd_, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(loopback_only ? INADDR_LOOPBACK : INADDR_ANY);
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  if (bind(listen_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 || listen(listen_fd_, 16) != 0) {
    const std::string why = std::strerror(errno);
    close(listen_fd_);
    throw std::runtime_error("live view: cannot listen on port " + std::to_string(port) + ": " + why +
                             " (run.foxglove_port; 0 turns the live view off)");
  }
  set_nonblocking(listen_fd_);
  if (pipe2(wake_fd_, O_CLOEXEC | O_NONBLOCK) != 0) {
    close(listen_fd_);
    throw std::runtime_error(std::string("live view: pipe: ") + std::strerror(errno));
  }
  nlohmann::json list = nlohmann::json::array();
  for (std::size_t i = 0; i < channels_.size(); ++i) {
    list.push_back({{"id", i + 1},
                    {"topic", channels_[i].topic},
                    {"encoding", "cdr"},
                    {"schemaName", channels_[i].schema_name},
                    {"schema", schema_text},
                    {"schemaEncoding", "omgidl"}});
  }
  advertise_ = nlohmann::json{{"op", "advertise"}, {"channels", list}}.dump();
  server_info_ = nlohmann::json{{"op", "serverInfo"},
                                {"name", "tribo-monitor"},
                                {"capabilities", nlohmann::json::array()},
                                {"supportedEncodings", nlohmann::json::array()},
                                {"metadata", nlohmann::json::object()},
                                {"sessionId", std::to_string(::getpid())}}
                     .dump();
  thread_ = std::thread([this] { serve(); });
}

LiveServer::~LiveServer() {
  done_.store(true);
  const char b = 1;
  [[maybe_unused]] const ssize_t w = write(wake_fd_[1], &b, 1);
  if (thread_.joinable()) thread_.join();
  for (auto& c : clients_) close(c->fd);
  close(listen_fd_);
  close(wake_fd_[0]);
  close(wake_fd_[1]);
}

LiveServer::Counts LiveServer::counts() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return counts_;
}

void LiveServer::send_frame(Client& c, std::uint8_t opcode, const void* data, std::size_t size) {
  append_header(c.out, opcode, size);
  const auto* p = static_cast<const std::uint8_t*>(data);
  c.out.insert(c.out.end(), p, p + size);
}

void LiveServer::send_status(Client& c, int level, const std::string& message) {
  const std::string s = nlohmann::json{{"op", "status"}, {"level", level}, {"message", message}}.dump();
  send_frame(c, kText, s.data(), s.size());
}

void LiveServer::publish(const std::string& topic, std::uint64_t timestamp_ns, const std::uint8_t* data,
                         std::size_t size) {
  std::uint16_t channel = 0;
  for (std::size_t i = 0; i < channels_.size(); ++i) {
    if (channels_[i].topic == topic) channel = static_cast<std::uint16_t>(i + 1);
  }
  if (channel == 0) return;
  std::vector<std::uint8_t> body(13 + size);
  body[0] = 0x01;  // message data
  for (int i = 0; i < 8; ++i) body[5 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(timestamp_ns >> (8 * i));
  std::memcpy(body.data() + 13, data, size);
  bool queued = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto& c : clients_) {
      if (!c->upgraded || c->closing) continue;
      for (const auto& [id, ch] : c->subscriptions) {
        if (ch != channel) continue;
        if (c->pending() + body.size() + 10 > kClientBufferBytes) {
          ++c->dropped;
          ++counts_.frames_dropped;
          continue;
        }
        for (int i = 0; i < 4; ++i) body[1 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(id >> (8 * i));
        send_frame(*c, kBinary, body.data(), body.size());
        ++counts_.frames_sent;
        queued = true;
      }
    }
  }
  if (queued) {
    const char b = 1;
    [[maybe_unused]] const ssize_t w = write(wake_fd_[1], &b, 1);  // a full pipe already wakes the thread
  }
}

void LiveServer::serve() {
  pthread_setname_np(pthread_self(), "tribo-live");
  std::vector<pollfd> fds;
  while (!done_.load()) {
    fds.clear();
    fds.push_back({listen_fd_, POLLIN, 0});
    fds.push_back({wake_fd_[0], POLLIN, 0});
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (const auto& c : clients_) {
        fds.push_back({c->fd, static_cast<short>(POLLIN | (c->pending() > 0 ? POLLOUT : 0)), 0});
      }
    }
    if (poll(fds.data(), fds.size(), 200) < 0 && errno != EINTR) break;
    if (fds[1].revents & POLLIN) {
      char drain[256];
      while (read(wake_fd_[0], drain, sizeof drain) > 0) {
      }
    }
    if (fds[0].revents & POLLIN) accept_clients();
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto it = clients_.begin(); it != clients_.end();) {
      Client& c = **it;
      const bool ok = read_from(c) && flush(c) && !(c.closing && c.pending() == 0);
      if (ok) {
        ++it;
        continue;
      }
      spdlog::info("live view: {} disconnected ({} frames dropped for it)", c.peer, c.dropped);
      close(c.fd);
      it = clients_.erase(it);
    }
  }
  going_away();
}

void LiveServer::going_away() {
  // RFC 6455, 7.4.1: 1001, the server is going away. Each client gets what was queued for it, then the close
  // frame, for up to kGoingAwayMs: a client that reads nothing does not hold the monitor's exit.
  const std::uint8_t code[2] = {0x03, 0xE9};
  std::vector<pollfd> fds;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto& c : clients_) {
      if (c->upgraded && !c->closing) send_frame(*c, kClose, code, sizeof code);
    }
  }
  const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(kGoingAwayMs);
  while (std::chrono::steady_clock::now() < until) {
    fds.clear();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (auto& c : clients_) {
        if (c->pending() > 0 && flush(*c) && c->pending() > 0) fds.push_back({c->fd, POLLOUT, 0});
      }
    }
    if (fds.empty() || poll(fds.data(), fds.size(), 50) < 0) return;
  }
}

void LiveServer::accept_clients() {
  for (;;) {
    sockaddr_in addr{};
    socklen_t len = sizeof addr;
    const int fd = accept4(listen_fd_, reinterpret_cast<sockaddr*>(&addr), &len, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) return;
    auto c = std::make_unique<Client>();
    c->fd = fd;
    char ip[INET_ADDRSTRLEN] = "?";
    inet_ntop(AF_INET, &addr.sin_addr, ip, sizeof ip);
    c->peer = std::string(ip) + ":" + std::to_string(ntohs(addr.sin_port));
    std::lock_guard<std::mutex> lock(mutex_);
    ++counts_.clients;
    clients_.push_back(std::move(c));
  }
}

bool LiveServer::read_from(Client& c) {
  char buf[65536];
  for (;;) {
    const ssize_t n = recv(c.fd, buf, sizeof buf, 0);
    if (n > 0) {
      c.in.append(buf, static_cast<std::size_t>(n));
      if (c.in.size() > 2 * kMaxRequestBytes) return false;  // flooding us: drop it
      continue;
    }
    if (n == 0) return false;  // the client closed
    if (errno == EAGAIN || errno == EWOULDBLOCK) break;
    return false;
  }
  if (!c.upgraded) return handshake(c);
  return handle_frames(c);
}

bool LiveServer::flush(Client& c) {
  while (c.pending() > 0) {
    const ssize_t n = send(c.fd, c.out.data() + c.sent, c.pending(), MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) {
      c.sent += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
    return false;
  }
  if (c.sent > 0 && c.sent == c.out.size()) {
    c.out.clear();
    c.sent = 0;
  } else if (c.sent > (1u << 20)) {  // keep the buffer from growing at the front
    c.out.erase(c.out.begin(), c.out.begin() + static_cast<std::ptrdiff_t>(c.sent));
    c.sent = 0;
  }
  return true;
}

bool LiveServer::handshake(Client& c) {
  const auto end = c.in.find("\r\n\r\n");
  if (end == std::string::npos) return c.in.size() <= kMaxRequestBytes;
  const std::string request = c.in.substr(0, end);
  c.in.erase(0, end + 4);
  const Upgrade u = parse_upgrade(request);
  const bool websocket = u.websocket;
  const std::string& protocol = u.protocol;
  if (!websocket || protocol.empty()) {
    ++counts_.bad_requests;
    const std::string why = !websocket ? "not a WebSocket upgrade (RFC 6455)"
                                       : "no supported subprotocol: offer foxglove.websocket.v1 or foxglove.sdk.v1";
    spdlog::warn("live view: refused {}: {}", c.peer, why);
    const std::string response = "HTTP/1.1 400 Bad Request\r\nContent-Type: text/plain\r\nConnection: close\r\n"
                                 "Content-Length: " + std::to_string(why.size() + 1) + "\r\n\r\n" + why + "\n";
    c.out.insert(c.out.end(), response.begin(), response.end());
    c.closing = true;
    return true;
  }
  const std::string response = "HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                               "Sec-WebSocket-Accept: " + accept_key(u.key) +
                               "\r\nSec-WebSocket-Protocol: " + protocol + "\r\n\r\n";
  c.out.insert(c.out.end(), response.begin(), response.end());
  c.upgraded = true;
  send_frame(c, kText, server_info_.data(), server_info_.size());
  send_frame(c, kText, advertise_.data(), advertise_.size());
  spdlog::info("live view: {} connected ({})", c.peer, protocol);
  return handle_frames(c);
}

bool LiveServer::handle_frames(Client& c) {
  while (!c.closing) {
    FrameHeader h;
    if (!read_header(reinterpret_cast<const std::uint8_t*>(c.in.data()), c.in.size(), h)) return true;
    const bool fin = h.fin;
    const std::uint8_t opcode = h.opcode;
    auto fail = [&](const char* why) {
      ++counts_.bad_requests;
      if (c.logged++ < kLoggedPerClient) spdlog::warn("live view: closing {}: {}", c.peer, why);
      const std::uint8_t code[2] = {0x03, 0xEA};  // 1002: protocol error
      send_frame(c, kClose, code, sizeof code);
      c.closing = true;
      return true;
    };
    if (!h.masked) return fail("an unmasked client frame (RFC 6455, 5.1)");
    if (h.length > kMaxRequestBytes) return fail("a frame beyond 1 MiB");
    if (c.in.size() < h.size + h.length) return true;
    std::string payload = c.in.substr(h.size, static_cast<std::size_t>(h.length));
    mask_payload(reinterpret_cast<std::uint8_t*>(payload.data()), payload.size(), h.mask);
    c.in.erase(0, h.size + static_cast<std::size_t>(h.length));
    if (opcode == kClose) {
      send_frame(c, kClose, payload.data(), std::min<std::size_t>(payload.size(), 2));
      c.closing = true;
      return true;
    }
    if (opcode == kPing) {
      send_frame(c, kPong, payload.data(), payload.size());
      continue;
    }
    if (opcode == kPong) continue;
    if (opcode == kContinuation) {
      if (c.fragment_opcode == 0) return fail("a continuation without a first fragment");
      c.fragments += payload;
      if (c.fragments.size() > kMaxRequestBytes) return fail("a fragmented message beyond 1 MiB");
      if (!fin) continue;
      payload.swap(c.fragments);
      c.fragments.clear();
      const std::uint8_t first = c.fragment_opcode;
      c.fragment_opcode = 0;
      if (first == kText) handle_request(c, payload);
      continue;
    }
    if (opcode != kText && opcode != kBinary) return fail("an unknown frame opcode");
    if (!fin) {
      c.fragment_opcode = opcode;
      c.fragments = payload;
      continue;
    }
    if (opcode == kText) {
      handle_request(c, payload);
    } else {
      ++counts_.bad_requests;
      send_status(c, 2, "this server takes no client messages (no clientPublish capability)");
    }
  }
  return true;
}

void LiveServer::handle_request(Client& c, const std::string& text) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  auto refuse = [&](const std::string& why) {
    ++counts_.bad_requests;
    if (c.logged++ < kLoggedPerClient) spdlog::warn("live view: {}: {}", c.peer, why);
    send_status(c, 2, why);
  };
  if (!j.is_object() || !j.contains("op") || !j["op"].is_string()) return refuse("not a JSON request with an op");
  const std::string op = j["op"];
  if (op == "subscribe" && j.contains("subscriptions") && j["subscriptions"].is_array()) {
    for (const auto& s : j["subscriptions"]) {
      if (!s.is_object() || !s.contains("id") || !s.contains("channelId") || !s["id"].is_number_unsigned() ||
          !s["channelId"].is_number_unsigned()) {
        refuse("a subscription needs an unsigned id and channelId");
        continue;
      }
      const auto id = s["id"].get<std::uint64_t>(), channel = s["channelId"].get<std::uint64_t>();
      if (channel == 0 || channel > channels_.size()) {
        refuse("subscribe: no channel " + std::to_string(channel));
      } else if (id > 0xFFFFFFFFULL || c.subscriptions.count(static_cast<std::uint32_t>(id))) {
        refuse("subscribe: subscription id " + std::to_string(id) + " is taken or too large");
      } else {
        c.subscriptions[static_cast<std::uint32_t>(id)] = static_cast<std::uint16_t>(channel);
      }
    }
  } else if (op == "unsubscribe" && j.contains("subscriptionIds") && j["subscriptionIds"].is_array()) {
    for (const auto& id : j["subscriptionIds"]) {
      if (id.is_number_unsigned()) c.subscriptions.erase(static_cast<std::uint32_t>(id.get<std::uint64_t>()));
    }
  } else {
    refuse("unsupported request '" + op + "' (this server offers subscribe and unsubscribe)");
  }
}

}  // namespace tribo::monitor_node
