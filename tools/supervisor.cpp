#include "tools/supervisor.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <thread>

#include "tribo/common/signals.hpp"

extern char** environ;

namespace tribo::up {
namespace {
namespace fs = std::filesystem;

fs::path bin_dir() { return fs::read_symlink("/proc/self/exe").parent_path(); }

// A datagram socket in the abstract namespace ("@name" in NOTIFY_SOCKET: no file to clean up). Returns the fd.
int notify_socket(const std::string& name) {
  const int fd = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd < 0) throw std::runtime_error(std::string("cannot create a notify socket: ") + std::strerror(errno));
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path + 1, name.data(), std::min(name.size(), sizeof addr.sun_path - 2));
  const auto len = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + 1 + name.size());
  if (bind(fd, reinterpret_cast<sockaddr*>(&addr), len) != 0) {
    close(fd);
    throw std::runtime_error(std::string("cannot bind the notify socket @") + name + ": " + std::strerror(errno));
  }
  return fd;
}

bool reap(Child& c, bool block) {
  if (!c.running) return true;
  if (waitpid(c.pid, &c.status, block ? 0 : WNOHANG) == c.pid) c.running = false;
  return !c.running;
}

}  // namespace

bool Child::ok() const { return WIFEXITED(status) && WEXITSTATUS(status) == 0; }

Supervisor::~Supervisor() {
  for (auto& c : children_) {
    if (c->running) {
      kill(c->pid, SIGKILL);
      reap(*c, true);
    }
    if (c->notify_fd >= 0) close(c->notify_fd);
  }
}

Child& Supervisor::start(const std::string& name, const std::vector<std::string>& args) {
  const std::string exe = (bin_dir() / name).string();
  if (!fs::exists(exe)) throw std::runtime_error(exe + " not found: build the project first (scripts/build)");
  auto c = std::make_unique<Child>();
  c->name = name;
  const std::string socket_name =
      "tribo-up-" + std::to_string(getpid()) + "-" + std::to_string(children_.size()) + "-" + name;
  c->notify_fd = notify_socket(socket_name);
  // The environment, with our NOTIFY_SOCKET instead of any inherited one (and no systemd watchdog: we are not it).
  std::vector<std::string> env;
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string v(*e);
    if (v.rfind("NOTIFY_SOCKET=", 0) != 0 && v.rfind("WATCHDOG_", 0) != 0 && v.rfind("TRIBO_SUPERVISOR_PID=", 0) != 0) {
      env.push_back(v);
    }
  }
  env.push_back("NOTIFY_SOCKET=@" + socket_name);
  env.push_back("TRIBO_SUPERVISOR_PID=" + std::to_string(getpid()));  // it stops itself once we are gone
  std::vector<char*> envp, argv;
  for (auto& v : env) envp.push_back(v.data());
  envp.push_back(nullptr);
  argv.push_back(const_cast<char*>(exe.c_str()));
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const StopSafeSpawn attributes;
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (!log_path_.empty()) {
    posix_spawn_file_actions_addopen(&actions, 1, log_path_.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    posix_spawn_file_actions_adddup2(&actions, 1, 2);
  }
  const int spawned = posix_spawn(&c->pid, exe.c_str(), &actions, attributes.get(), argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  if (spawned != 0) {
    close(c->notify_fd);
    throw std::runtime_error("cannot start " + exe);
  }
  c->running = true;
  children_.push_back(std::move(c));
  return *children_.back();
}

bool Supervisor::wait_ready(Child& c, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  char buf[4096];
  while (!c.ready) {
    if (reap(c, false) || stop_requested()) return false;
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return false;
    pollfd p{c.notify_fd, POLLIN, 0};
    if (poll(&p, 1, static_cast<int>(std::min<long>(left.count(), 50))) <= 0) continue;
    const ssize_t n = recv(c.notify_fd, buf, sizeof buf - 1, 0);
    if (n <= 0) continue;
    buf[n] = '\0';
    // Newline-separated assignments (sd_notify(3)); READY=1 on a line of its own.
    for (const char* line = buf; *line != '\0';) {
      const char* end = std::strchr(line, '\n');
      const std::size_t len = end ? static_cast<std::size_t>(end - line) : std::strlen(line);
      if (len == 7 && std::strncmp(line, "READY=1", 7) == 0) c.ready = true;
      line += len + (end ? 1 : 0);
    }
  }
  return true;
}

Child* Supervisor::exited() {
  for (auto& c : children_) {
    if (c->running && reap(*c, false)) return c.get();
  }
  return nullptr;
}

void Supervisor::wait_exit(Child& c) { reap(c, true); }

bool Supervisor::stop(Child& c, double timeout_s) {
  if (c.running) {
    kill(c.pid, SIGTERM);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (!reap(c, false) && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    if (c.running) {
      std::fprintf(stderr, "[tribo] %s did not stop within %.0f s: killing it\n", c.name.c_str(), timeout_s);
      kill(c.pid, SIGKILL);
      reap(c, true);
    }
  }
  return c.ok();
}

bool Supervisor::stop_all(double timeout_s, double monitor_timeout_s) {
  // The plants (and drives) of every machine first, then the controllers, each in reverse start order, then every
  // monitor at once: each writes its report, and none of them waits for another machine's.
  auto stage = [](const Child& c) { return c.name == "tribo-monitor" ? 2 : (c.name == "tribo-controller" ? 1 : 0); };
  for (int s = 0; s < 2; ++s) {
    for (auto it = children_.rbegin(); it != children_.rend(); ++it) {
      if (stage(**it) == s) stop(**it, timeout_s);
    }
  }
  for (auto& c : children_) {
    if (stage(*c) == 2 && c->running) kill(c->pid, SIGTERM);
  }
  for (auto& c : children_) {
    if (stage(*c) == 2) stop(*c, monitor_timeout_s);
  }
  bool all_ok = true;
  for (const auto& c : children_) {
    if (!c->ok()) {
      std::fprintf(stderr, "[tribo] %s ended with status %d\n", c->name.c_str(), c->status);
      all_ok = false;
    }
  }
  return all_ok;
}

}  // namespace tribo::up
