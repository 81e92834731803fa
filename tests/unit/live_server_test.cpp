// The live view's server (monitor/node/live_server.hpp) alone, with a raw socket client: the RFC 6455 handshake
// (its own example key), the Foxglove protocol's serverInfo, advertise, subscribe and binary message frames, and a
// client that never reads: its frames are dropped and counted while the server carries on.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "live_server.hpp"

using tribo::monitor_node::LiveChannel;
using tribo::monitor_node::LiveServer;

namespace {

int test_port() { return 20000 + static_cast<int>(::getpid() % 5000); }

// A blocking client socket with a receive timeout.
class RawClient {
 public:
  explicit RawClient(int port) {
    fd_ = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    for (int i = 0; i < 50 && connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    timeval tv{2, 0};
    setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  }
  ~RawClient() { close(fd_); }
  void send_text(const std::string& s) { ::send(fd_, s.data(), s.size(), MSG_NOSIGNAL); }
  // A masked client text frame.
  void send_frame(const std::string& payload, std::uint8_t opcode = 0x1) {
    std::string f;
    f += static_cast<char>(0x80 | opcode);
    f += static_cast<char>(0x80 | payload.size());  // the requests here are < 126 bytes
    const char key[4] = {9, 8, 7, 6};
    f.append(key, 4);
    for (std::size_t i = 0; i < payload.size(); ++i) f += static_cast<char>(payload[i] ^ key[i % 4]);
    send_text(f);
  }
  // The HTTP response head.
  std::string read_head() {
    std::string s;
    char c;
    while (s.find("\r\n\r\n") == std::string::npos && recv(fd_, &c, 1, 0) == 1) s += c;
    return s;
  }
  // One server frame: its opcode and payload; opcode -1 on a timeout or a closed connection.
  std::pair<int, std::string> read_frame() {
    std::uint8_t h[2];
    if (!read_exact(h, 2)) return {-1, ""};
    std::uint64_t len = h[1] & 0x7F;
    if (len >= 126) {
      std::uint8_t ext[8];
      const std::size_t n = len == 126 ? 2 : 8;
      if (!read_exact(ext, n)) return {-1, ""};
      len = 0;
      for (std::size_t i = 0; i < n; ++i) len = (len << 8) | ext[i];
    }
    std::string payload(static_cast<std::size_t>(len), '\0');
    if (len > 0 && !read_exact(payload.data(), payload.size())) return {-1, ""};
    return {h[0] & 0x0F, payload};
  }

 private:
  bool read_exact(void* p, std::size_t n) {
    auto* c = static_cast<char*>(p);
    while (n > 0) {
      const ssize_t r = recv(fd_, c, n, 0);
      if (r <= 0) return false;
      c += r;
      n -= static_cast<std::size_t>(r);
    }
    return true;
  }
  int fd_;
};

const char* kHandshake =
    "GET / HTTP/1.1\r\nHost: x\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: "
    "dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n";

std::vector<LiveChannel> channels() { return {{"tribo/a", "tribo::msg::A"}, {"tribo/b", "tribo::msg::B"}}; }

}  // namespace

TEST(LiveServer, AcceptsTheHandshakeAndAdvertisesEveryChannel) {
  LiveServer server(test_port(), true, channels(), "module tribo { module msg { struct A { long x; }; }; };");
  RawClient c(server.port());
  c.send_text(kHandshake);
  const std::string head = c.read_head();
  EXPECT_NE(head.find("101 Switching Protocols"), std::string::npos) << head;
  EXPECT_NE(head.find("Sec-WebSocket-Accept: s3pPLMBiTxaQ9kYGzzhZRbK+xOo="), std::string::npos)
      << "RFC 6455's own example key and answer";
  EXPECT_NE(head.find("Sec-WebSocket-Protocol: foxglove.websocket.v1"), std::string::npos);
  const auto info = c.read_frame();
  ASSERT_EQ(info.first, 1);
  EXPECT_EQ(nlohmann::json::parse(info.second)["op"], "serverInfo");
  const auto adv = c.read_frame();
  ASSERT_EQ(adv.first, 1);
  const auto a = nlohmann::json::parse(adv.second);
  EXPECT_EQ(a["op"], "advertise");
  ASSERT_EQ(a["channels"].size(), 2U);
  EXPECT_EQ(a["channels"][0]["id"], 1);
  EXPECT_EQ(a["channels"][1]["topic"], "tribo/b");
  EXPECT_EQ(a["channels"][0]["encoding"], "cdr");
  EXPECT_EQ(a["channels"][0]["schemaEncoding"], "omgidl");
}

TEST(LiveServer, RefusesAClientWithoutTheProtocolsSubprotocol) {
  LiveServer server(test_port() + 1, true, channels(), "");
  RawClient c(server.port());
  std::string h = kHandshake;
  h.replace(h.find("foxglove.websocket.v1"), 21, "chat");
  c.send_text(h);
  EXPECT_NE(c.read_head().find("400 Bad Request"), std::string::npos);
  EXPECT_EQ(server.counts().bad_requests, 1U);
}

TEST(LiveServer, SendsEachMessageToEachSubscriptionInTheProtocolsBinaryFrame) {
  LiveServer server(test_port() + 2, true, channels(), "");
  RawClient c(server.port());
  c.send_text(kHandshake);
  c.read_head();
  c.read_frame();
  c.read_frame();
  c.send_frame(R"({"op":"subscribe","subscriptions":[{"id":42,"channelId":2}]})");
  c.send_frame(R"({"op":"subscribe","subscriptions":[{"id":43,"channelId":9}]})");
  const auto status = c.read_frame();  // the refusal of channel 9
  ASSERT_EQ(status.first, 1);
  EXPECT_NE(status.second.find("no channel 9"), std::string::npos) << status.second;
  const std::uint8_t payload[3] = {0xAA, 0xBB, 0xCC};
  server.publish("tribo/a", 5, payload, 3);  // not subscribed: nothing comes
  server.publish("tribo/b", 0x0102030405060708ULL, payload, 3);
  const auto m = c.read_frame();
  ASSERT_EQ(m.first, 2) << "a binary frame";
  ASSERT_EQ(m.second.size(), 1U + 4 + 8 + 3);
  const auto* b = reinterpret_cast<const std::uint8_t*>(m.second.data());
  EXPECT_EQ(b[0], 0x01) << "message data";
  EXPECT_EQ(b[1] | (b[2] << 8) | (b[3] << 16) | (b[4] << 24), 42) << "the client's subscription id";
  std::uint64_t t = 0;
  for (int i = 0; i < 8; ++i) t |= static_cast<std::uint64_t>(b[5 + i]) << (8 * i);
  EXPECT_EQ(t, 0x0102030405060708ULL) << "little-endian timestamp";
  EXPECT_EQ(std::memcmp(b + 13, payload, 3), 0);
  EXPECT_EQ(server.counts().bad_requests, 1U);
}

TEST(LiveServer, AClientThatNeverReadsLosesFramesCountedAndTheServerCarriesOn) {
  LiveServer server(test_port() + 3, true, channels(), "");
  {
    RawClient slow(server.port());
    slow.send_text(kHandshake);
    slow.read_head();
    slow.read_frame();
    slow.read_frame();
    slow.send_frame(R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":1}]})");
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the subscription is in
    const std::vector<std::uint8_t> big(64 * 1024, 0x55);
    constexpr int kMessages = 512;  // 32 MiB: beyond the client's buffer and the kernel's
    // publish() never waits for the client (were it to, this loop would never end).
    for (int i = 0; i < kMessages; ++i) server.publish("tribo/a", static_cast<std::uint64_t>(i), big.data(), big.size());
    const LiveServer::Counts n = server.counts();
    EXPECT_GT(n.frames_dropped, 0U);
    EXPECT_EQ(n.frames_sent + n.frames_dropped, static_cast<std::uint64_t>(kMessages));
  }
  RawClient next(server.port());  // the server carries on
  next.send_text(kHandshake);
  EXPECT_NE(next.read_head().find("101"), std::string::npos);
}
