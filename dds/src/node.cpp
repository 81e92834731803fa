#include "tribo/dds/node.hpp"

#include <spdlog/sinks/stdout_color_sinks.h>

#include <cmath>
#include <stdexcept>

namespace tribo::dds {

void add_common_options(CLI::App& app, CommonOptions& o) {
  app.add_option("--config", o.config_files,
                 "YAML parameter file (see `tribo params`); repeatable, later files override earlier ones (a scenario, "
                 "then a controller preset)")
      ->check(CLI::ExistingFile);
  app.add_option("--set", o.overrides, "override one parameter: section.key=value (repeatable)");
  app.add_option("--qos", o.qos_file, "Fast DDS QoS profile file (default: qos.xml in tribo's share directory: /usr/share/tribo installed, config/ in a build tree)");
  app.add_option("--secure", o.secure_dir, "DDS-Security: the key directory of `tribo keys init` (default: off)");
  app.add_option("--role", o.role, "DDS-Security: the identity to run as (default: this process's own role)");
}

Security security_for(const CommonOptions& o, const char* default_role) {
  if (o.secure_dir.empty()) {
    spdlog::warn("no DDS-Security (--secure DIR turns it on): any program that joins this DDS domain can read "
                 "tribo's topics and command the table; the plant logs each change of the writer it obeys and the "
                 "controller stops an axis another writer drives");
  }
  return Security{o.secure_dir, o.role.empty() ? default_role : o.role, ""};
}

void setup_logging(const std::string& process_name) {
  auto logger = spdlog::stderr_color_mt(process_name);
  logger->set_pattern("[%H:%M:%S.%e] [%n] [%^%l%$] %v");
  spdlog::set_default_logger(logger);
}

void log_realtime_outcome(const RtOutcome& out, const RtRequest& req) {
  for (const auto& w : out.warnings) spdlog::warn("{}", w);
  spdlog::info("real-time: SCHED_FIFO {} (priority {}), CPU {}, memory {}", out.fifo ? "on" : "off",
               req.fifo_priority, out.pinned ? std::to_string(req.cpu) : std::string("any"),
               out.locked ? (req.lock_all_now ? "locked (all pages now)" : "locked (each page from its first use)")
                          : "not locked");
}

msg::Scheme to_msg(Scheme s) noexcept {
  switch (s) {
    case Scheme::none: return msg::SCHEME_NONE;
    case Scheme::constant: return msg::SCHEME_CONSTANT;
    case Scheme::position: return msg::SCHEME_POSITION;
    case Scheme::asymmetric: return msg::SCHEME_ASYMMETRIC;
  }
  return msg::SCHEME_NONE;
}

Scheme from_msg(msg::Scheme s) noexcept {
  switch (s) {
    case msg::SCHEME_NONE: return Scheme::none;
    case msg::SCHEME_CONSTANT: return Scheme::constant;
    case msg::SCHEME_POSITION: return Scheme::position;
    case msg::SCHEME_ASYMMETRIC: return Scheme::asymmetric;
  }
  return Scheme::none;
}

msg::FrictionProfile to_msg(const ProfileSet& profiles, std::uint32_t machine, unsigned axis, msg::ProfileRole role,
                            double scale_c) {
  const auto& f = profiles.forward.values_n();
  if (f.size() > TRIBO_MAX_PROFILE_SEGMENTS) {
    throw std::invalid_argument("profile has " + std::to_string(f.size()) + " segments; the topic carries at most " +
                                std::to_string(TRIBO_MAX_PROFILE_SEGMENTS));
  }
  msg::FrictionProfile m;
  m.machine(machine);
  m.axis(axis);
  m.role(role);
  m.count(static_cast<uint32_t>(f.size()));
  m.period_m(profiles.forward.period_m());
  m.origin_m(profiles.forward.origin_m());
  m.scale_c(scale_c);
  m.asymmetric(profiles.asymmetric);
  for (std::size_t i = 0; i < f.size(); ++i) {
    m.forward_n()[i] = f[i];
    m.backward_n()[i] = profiles.backward.values_n()[i];
  }
  return m;
}

ProfileSet from_msg(const msg::FrictionProfile& m) {
  if (m.count() == 0 || m.count() > TRIBO_MAX_PROFILE_SEGMENTS) {
    throw std::invalid_argument("profile message: segment count " + std::to_string(m.count()) + " out of range");
  }
  std::vector<double> f(m.forward_n().begin(), m.forward_n().begin() + m.count());
  std::vector<double> b(m.backward_n().begin(), m.backward_n().begin() + m.count());
  FrictionProfile fwd(m.period_m(), m.origin_m(), std::move(f));
  if (!m.asymmetric()) return ProfileSet::symmetric(fwd);
  return ProfileSet{fwd, FrictionProfile(m.period_m(), m.origin_m(), std::move(b)), true};
}

}  // namespace tribo::dds
