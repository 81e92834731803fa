#pragma once
// The live view: tribo-monitor serves the Foxglove WebSocket protocol (foxglove.websocket.v1, and the same protocol
// under the name newer clients ask for, foxglove.sdk.v1), so Foxglove (or any client of the protocol) can watch the
// loop while it runs. Off the real-time path: the monitor's listeners hand it each sample they took, already
// serialized for record.mcap (mcap_recorder.hpp), and one thread of its own serves every client.
//
// The protocol (github.com/foxglove/ws-protocol, docs/spec.md): on connection the server sends `serverInfo` and
// `advertise` (one channel per tribo topic: encoding `cdr`, schema encoding `omgidl`, schema idl/tribo.idl); the
// client sends `subscribe` with subscription ids of its own choosing, and `unsubscribe`; each message goes to each
// subscription as a binary frame: opcode 0x01, uint32 subscription id, uint64 timestamp ns, payload,
// little-endian. WebSocket (RFC 6455) is written here: the upgrade, the accept key and frame headers in
// websocket.hpp; reading masked client frames, text, binary, ping, pong, close and fragments in live_server.cpp.
//
// A client never slows the recording: publish() only copies into each subscribed client's bounded outgoing buffer
// (kClientBufferBytes) and a message that does not fit is dropped for that client and counted. Garbage (a frame
// that is not a WebSocket frame, JSON that is not a request, a subscription to an unknown channel) is answered
// with a `status` message or a close, logged, and counted; the server carries on.
#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace tribo::monitor_node {

struct LiveChannel {
  std::string topic, schema_name;  // the DDS topic and its IDL type
};

class LiveServer {
 public:
  static constexpr std::size_t kClientBufferBytes = 8u << 20;  // per client: about 10 s of the status topic
  static constexpr int kGoingAwayMs = 1000;  // how long the server, stopping, flushes what its clients were sent

  // Setup: listens on port, on every interface or (loopback_only) on 127.0.0.1 alone; channels advertised in this
  // order (ids 1, 2, ...). Throws std::runtime_error with the port and the reason (taken, say).
  LiveServer(int port, bool loopback_only, std::vector<LiveChannel> channels, const char* schema_text);
  ~LiveServer();  // closes every connection and joins the thread
  LiveServer(const LiveServer&) = delete;
  LiveServer& operator=(const LiveServer&) = delete;

  // From any thread: one message of `topic` (ignored for a topic not advertised), its payload as recorded.
  void publish(const std::string& topic, std::uint64_t timestamp_ns, const std::uint8_t* data, std::size_t size);

  struct Counts {
    std::uint64_t clients = 0;         // connections accepted so far
    std::uint64_t frames_sent = 0;     // message frames queued to clients
    std::uint64_t frames_dropped = 0;  // message frames dropped: a client's buffer was full
    std::uint64_t bad_requests = 0;    // garbage: bad frames, unknown requests or channels
  };
  Counts counts() const;
  int port() const { return port_; }

 private:
  struct Client;
  void serve();
  void going_away();  // at the end: flush every client and close with 1001
  void accept_clients();
  // Reads what the client sent; false once the connection is to be closed.
  bool read_from(Client& c);
  bool handshake(Client& c);
  bool handle_frames(Client& c);
  void handle_request(Client& c, const std::string& text);
  void send_frame(Client& c, std::uint8_t opcode, const void* data, std::size_t size);  // under mutex_
  void send_status(Client& c, int level, const std::string& message);
  bool flush(Client& c);  // writes what it can without blocking; false on a broken connection

  int port_;
  int listen_fd_ = -1;
  int wake_fd_[2] = {-1, -1};  // a pipe that wakes the server thread when there is something to send
  std::vector<LiveChannel> channels_;
  std::string advertise_;  // the advertise message, built once
  std::string server_info_;
  mutable std::mutex mutex_;
  std::vector<std::unique_ptr<Client>> clients_;
  Counts counts_;
  std::atomic<bool> done_{false};
  std::thread thread_;
};

}  // namespace tribo::monitor_node
