#pragma once
// What every tribo process shares at start-up: the common command-line options (params/ reads the parameter files
// and overrides they name: tribo::load_params), logging, the real-time set-up report, and the IDL <-> core
// conversions that are not specific to one node.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <cstdint>
#include <string>
#include <vector>

#include <fastdds/dds/common/InstanceHandle.hpp>

#include "tribo.h"
#include "tribo/common/profile.hpp"
#include "tribo/common/rt.hpp"
#include "tribo/common/vocabulary.hpp"
#include "tribo/dds/security.hpp"
#include "tribo/dds/writer_id.hpp"

namespace tribo::dds {

struct CommonOptions {
  std::vector<std::string> config_files;  // --config, in order
  std::vector<std::string> overrides; // --set key=value
  std::string qos_file;               // --qos
  std::string secure_dir;             // --secure: DDS-Security key directory, empty = off
  std::string role;                   // --role: the identity to use (default: the process's own)
};

void add_common_options(CLI::App& app, CommonOptions& options);
// The security settings of a process whose own role is default_role (security.hpp).
Security security_for(const CommonOptions& options, const char* default_role);
// spdlog to stderr with the process name in every line. Non-RT threads only.
void setup_logging(const std::string& process_name);
void log_realtime_outcome(const RtOutcome& outcome, const RtRequest& request);

// The scheme enum of the core <-> of the IDL. RT-safe.
msg::Scheme to_msg(Scheme scheme) noexcept;
Scheme from_msg(msg::Scheme scheme) noexcept;

// Setup only (the profile message is 16 KiB of arrays).
// machine: run.machine of the publisher (the profile's key is machine, axis and role).
msg::FrictionProfile to_msg(const ProfileSet& profiles, std::uint32_t machine, unsigned axis, msg::ProfileRole role,
                            double scale_c);
// Throws std::invalid_argument if the message does not hold a valid profile.
ProfileSet from_msg(const msg::FrictionProfile& m);

}  // namespace tribo::dds
