#pragma once
// The live view's client for `tribo bench latency --live-client`: it does what Foxglove does when it opens
// ws://127.0.0.1:PORT (the Foxglove WebSocket protocol, foxglove.websocket.v1): it upgrades the connection,
// subscribes to every channel the server advertises, and reads every message frame until the server closes, so
// the bench can measure what a watching client costs the loop and check that it lost nothing. It runs on a
// thread of its own, at normal priority, as a user's Foxglove would.
#include <atomic>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <thread>

namespace tribo::bench {

struct LiveClientCounts {
  bool connected = false;              // the upgrade succeeded (101, the right accept key and subprotocol)
  std::string protocol;                // the subprotocol the server chose
  std::size_t channels = 0;            // channels advertised
  std::uint64_t messages = 0;          // message frames received (opcode 0x01, a subscription of ours)
  std::uint64_t bytes = 0;             // their payload bytes
  std::uint64_t malformed = 0;         // frames that broke the protocol (unknown subscription, short frame, ...)
  std::map<std::string, std::uint64_t> per_topic;  // messages per advertised topic
  std::string error;                   // why it stopped early, if it did
};

class LiveClient {
 public:
  // Starts the thread: it connects to 127.0.0.1:port, retrying every 50 ms until the server listens.
  explicit LiveClient(int port);
  ~LiveClient();  // stop() and join
  LiveClient(const LiveClient&) = delete;
  LiveClient& operator=(const LiveClient&) = delete;

  // Ends the connection (if the server has not already closed it) and joins the thread.
  void stop();
  LiveClientCounts counts() const;

 private:
  void run();
  bool session(int fd);  // false when stopped or when the session failed (counts_.error says why)

  int port_;
  std::atomic<bool> stop_{false};
  mutable std::mutex mutex_;
  LiveClientCounts counts_;
  std::thread thread_;
};

}  // namespace tribo::bench
