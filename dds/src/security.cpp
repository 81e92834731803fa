#include "tribo/dds/security.hpp"

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "tribo/dds/topics.hpp"

namespace tribo::dds {
namespace fs = std::filesystem;

const std::vector<RoleGrant>& role_grants() {
  static const std::vector<RoleGrant> grants = {
      {"controller", "the active controller: drives the plant, publishes its status, configuration and model profile",
       {kMachineCommandTopic, kControllerStatusTopic, kControllerConfigTopic, kFrictionProfileTopic},
       {kMachineStateTopic, kOperatorRequestTopic, kConfigRequestTopic, kControllerConfigTopic, kControllerStatusTopic}},
      {"standby", "a hot standby controller (the same grants as the controller)",
       {kMachineCommandTopic, kControllerStatusTopic, kControllerConfigTopic, kFrictionProfileTopic},
       {kMachineStateTopic, kOperatorRequestTopic, kConfigRequestTopic, kControllerConfigTopic, kControllerStatusTopic}},
      {"plant", "tribo-plant-sim: publishes the table's state and true profile, takes commands",
       {kMachineStateTopic, kFrictionProfileTopic},
       {kMachineCommandTopic, kOperatorRequestTopic}},
      {"bridge", "tribo-drive-bridge: as the plant",
       {kMachineStateTopic, kFrictionProfileTopic},
       {kMachineCommandTopic, kOperatorRequestTopic}},
      {"monitor", "tribo-monitor: reads only",
       {},
       {kMachineStateTopic, kMachineCommandTopic, kControllerStatusTopic, kFrictionProfileTopic, kControllerConfigTopic}},
      {"calibrate", "tribo calibrate: drives the plant during a scan, publishes the measured profile",
       {kMachineCommandTopic, kFrictionProfileTopic},
       {kMachineStateTopic, kFrictionProfileTopic}},
      {"operator", "tribo enable|disable|configure: requests, and reads the answers",
       {kOperatorRequestTopic, kConfigRequestTopic},
       {kMachineStateTopic, kControllerStatusTopic, kControllerConfigTopic}},
  };
  return grants;
}

namespace {
const RoleGrant& grant_of(const std::string& role) {
  for (const auto& g : role_grants()) {
    if (role == g.role) return g;
  }
  std::string known;
  for (const auto& g : role_grants()) known += std::string(known.empty() ? "" : ", ") + g.role;
  throw std::runtime_error("security: unknown role '" + role + "' (roles: " + known + ")");
}

// Runs a shell command; returns its exit status and (stdout + stderr) output.
int run(const std::string& cmd, std::string* output = nullptr) {
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (p == nullptr) throw std::runtime_error("security: cannot run: " + cmd);
  std::string out;
  std::array<char, 512> buf{};
  while (std::fgets(buf.data(), static_cast<int>(buf.size()), p) != nullptr) out += buf.data();
  const int status = pclose(p);
  if (output != nullptr) *output = out;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

void must(const std::string& cmd, const std::string& what) {
  std::string out;
  if (run(cmd, &out) != 0) throw std::runtime_error("security: " + what + " failed: " + out);
}

std::string quote(const fs::path& p) { return "'" + p.string() + "'"; }

std::string subject_of(const std::string& role) { return "CN=" + role + ",O=tribo"; }

std::string utc(std::time_t t) {
  char b[32];
  std::tm tm{};
  gmtime_r(&t, &tm);
  std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%S", &tm);
  return b;
}

// protection "ENCRYPT": discovery, liveliness, RTPS messages, metadata and data all encrypted (AES-GCM).
// protection "NONE" (tribo keys init --protection auth): authentication and access control only. Only participants
// with an identity from the CA join (allow_unauthenticated_participants false), and each may read and write only
// the topics its signed permissions grant (read/write access control); no message is signed or encrypted, so
// someone who can forge packets on the wire is not stopped (that needs SIGN).
// protection "SIGN": discovery, liveliness and every RTPS message signed (GMAC), nothing encrypted; metadata and
// data get no protection of their own, the message's signature covers them (with data_protection_kind SIGN,
// Fast DDS 2.9.1 failed to decode the plant's commands: "Error decoding encoded payload" for every sample).
std::string governance_xml(const std::string& protection) {
  std::string xml = R"(<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>0</min><max>232</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>ENCRYPT</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
)";
  if (protection == "ENCRYPT") return xml;
  const char* message_kind = protection == "NONE" ? "NONE" : "SIGN";
  if (protection == "NONE") {
    for (const char* e : {"enable_discovery_protection", "enable_liveliness_protection"}) {
      const std::string from = std::string("<") + e + ">true<", to = std::string("<") + e + ">false<";
      for (std::size_t at = xml.find(from); at != std::string::npos; at = xml.find(from, at)) {
        xml.replace(at, from.size(), to);
      }
    }
  }
  auto set = [&xml](const std::string& element, const std::string& kind) {
    const std::string from = "<" + element + ">ENCRYPT<", to = "<" + element + ">" + kind + "<";
    for (std::size_t at = xml.find(from); at != std::string::npos; at = xml.find(from, at)) {
      xml.replace(at, from.size(), to);
    }
  };
  for (const char* e : {"discovery_protection_kind", "liveliness_protection_kind", "rtps_protection_kind"}) {
    set(e, message_kind);
  }
  for (const char* e : {"metadata_protection_kind", "data_protection_kind"}) set(e, "NONE");
  return xml;
}

std::string permissions_xml(const RoleGrant& g, std::time_t from, std::time_t to) {
  std::ostringstream x;
  x << R"(<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name=")" << g.role << R"(">
      <subject_name>)" << subject_of(g.role) << R"(</subject_name>
      <validity><not_before>)" << utc(from) << "</not_before><not_after>" << utc(to) << R"(</not_after></validity>
      <allow_rule>
        <domains><id_range><min>0</min><max>232</max></id_range></domains>
)";
  auto topics = [&x](const char* tag, const std::vector<const char*>& list) {
    if (list.empty()) return;
    x << "        <" << tag << "><topics>";
    for (const char* t : list) x << "<topic>" << t << "</topic>";
    x << "</topics></" << tag << ">\n";
  };
  topics("publish", g.publish);
  topics("subscribe", g.subscribe);
  x << R"(      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
)";
  return x.str();
}

void sign(const fs::path& dir, const std::string& name) {
  must("openssl smime -sign -text -in " + quote(dir / (name + ".xml")) + " -out " + quote(dir / (name + ".p7s")) +
           " -signer " + quote(dir / "ca.pem") + " -inkey " + quote(dir / "ca_key.pem"),
       "signing " + name + ".xml");
}
}  // namespace

void init_keys(const std::string& dir_str, int days, const std::string& protection) {
  const fs::path dir(dir_str);
  if (days < 1) throw std::runtime_error("keys: --days must be >= 1");
  if (protection != "encrypt" && protection != "sign" && protection != "auth") {
    throw std::runtime_error("keys: --protection must be auth, sign or encrypt, not '" + protection + "'");
  }
  if (fs::exists(dir / "ca.pem")) {
    throw std::runtime_error("keys: " + (dir / "ca.pem").string() + " exists: use another directory, or remove it");
  }
  fs::create_directories(dir);
  const std::string d = std::to_string(days);
  // The CA's keyUsage must include digitalSignature: the S/MIME check of the signed documents needs it.
  must("openssl ecparam -name prime256v1 -genkey -noout -out " + quote(dir / "ca_key.pem"), "the CA key");
  must("openssl req -new -x509 -sha256 -key " + quote(dir / "ca_key.pem") + " -out " + quote(dir / "ca.pem") +
           " -days " + d + " -subj '/O=tribo/CN=tribo CA'" +
           " -addext 'basicConstraints=critical,CA:TRUE'" +
           " -addext 'keyUsage=critical,keyCertSign,cRLSign,digitalSignature'",
       "the CA certificate");
  {
    std::ofstream(dir / "identity.ext") << "keyUsage=critical,digitalSignature,keyAgreement\nbasicConstraints=CA:FALSE\n";
  }
  const std::time_t now = std::time(nullptr);
  for (const auto& g : role_grants()) {
    const std::string r = g.role;
    must("openssl ecparam -name prime256v1 -genkey -noout -out " + quote(dir / (r + "_key.pem")), r + "'s key");
    must("openssl req -new -sha256 -key " + quote(dir / (r + "_key.pem")) + " -out " + quote(dir / (r + ".csr")) +
             " -subj '/O=tribo/CN=" + r + "'",
         r + "'s certificate request");
    must("openssl x509 -req -sha256 -in " + quote(dir / (r + ".csr")) + " -CA " + quote(dir / "ca.pem") + " -CAkey " +
             quote(dir / "ca_key.pem") + " -CAcreateserial -days " + d + " -extfile " + quote(dir / "identity.ext") +
             " -out " + quote(dir / (r + ".pem")),
         r + "'s certificate");
    fs::remove(dir / (r + ".csr"));
    std::ofstream(dir / ("permissions_" + r + ".xml")) << permissions_xml(g, now - 3600, now + days * 86400L);
    sign(dir, "permissions_" + r);
  }
  std::ofstream(dir / "governance.xml")
      << governance_xml(protection == "sign" ? "SIGN" : (protection == "auth" ? "NONE" : "ENCRYPT"));
  // The private keys are readable by their owner only (the processes' user); the certificates and documents by all.
  fs::permissions(dir, fs::perms::owner_all, fs::perm_options::replace);
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (name.size() > 8 && name.compare(name.size() - 8, 8, "_key.pem") == 0) {
      fs::permissions(entry.path(), fs::perms::owner_read | fs::perms::owner_write, fs::perm_options::replace);
    }
  }
  sign(dir, "governance");
  fs::permissions(dir / "ca_key.pem", fs::perms::owner_read | fs::perms::owner_write);
}

void check_keys(const Security& s) {
  const fs::path dir(s.dir);
  grant_of(s.role);
  for (const std::string& f : std::vector<std::string>{"ca.pem", s.role + ".pem", s.role + "_key.pem", "governance.p7s",
                                                        "permissions_" + s.role + ".p7s"}) {
    if (!fs::exists(dir / f)) {
      throw std::runtime_error("security: " + (dir / f).string() + " is missing (make a key directory with `tribo keys "
                               "init DIR`)");
    }
  }
  std::string out;
  if (run("openssl verify -CAfile " + quote(dir / "ca.pem") + " " + quote(dir / (s.role + ".pem")), &out) != 0) {
    throw std::runtime_error("security: the identity " + (dir / (s.role + ".pem")).string() +
                             " is not valid under " + (dir / "ca.pem").string() + ": " + out);
  }
  const fs::path permissions_ca = s.permissions_ca.empty() ? dir / "ca.pem" : fs::path(s.permissions_ca);
  for (const std::string& doc : std::vector<std::string>{"governance", "permissions_" + s.role}) {
    const fs::path p7s = dir / (doc + ".p7s");
    if (run("openssl smime -verify -in " + quote(p7s) + " -CAfile " + quote(permissions_ca) + " -out /dev/null",
            &out) != 0) {
      throw std::runtime_error("security: " + p7s.string() + " is not signed by " + permissions_ca.string() + ": " +
                               out);
    }
  }
  // The identity's subject must be the one its permissions grant, in RFC 2253 order.
  run("openssl x509 -noout -subject -nameopt RFC2253 -in " + quote(dir / (s.role + ".pem")), &out);
  const std::string subject = out.substr(out.find('=') + 1, out.find_last_not_of("\n") - out.find('='));
  std::string doc;
  run("openssl smime -verify -noverify -in " + quote(dir / ("permissions_" + s.role + ".p7s")), &doc);
  if (doc.find("<subject_name>" + subject + "</subject_name>") == std::string::npos) {
    throw std::runtime_error("security: " + (dir / ("permissions_" + s.role + ".p7s")).string() +
                             " grants no permission to " + subject + " (the subject of " +
                             (dir / (s.role + ".pem")).string() + ")");
  }
  if (run("openssl x509 -noout -checkend 0 -in " + quote(dir / (s.role + ".pem")), &out) != 0) {
    throw std::runtime_error("security: " + (dir / (s.role + ".pem")).string() + " has expired");
  }
}

void apply_security(const Security& s, eprosima::fastdds::dds::DomainParticipantQos& qos) {
  const std::string dir = "file://" + fs::absolute(s.dir).string() + "/";
  auto& props = qos.properties().properties();
  props.emplace_back("dds.sec.auth.plugin", "builtin.PKI-DH");
  props.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_ca", dir + "ca.pem");
  props.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_certificate", dir + s.role + ".pem");
  props.emplace_back("dds.sec.auth.builtin.PKI-DH.private_key", dir + s.role + "_key.pem");
  props.emplace_back("dds.sec.access.plugin", "builtin.Access-Permissions");
  props.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions_ca",
                     s.permissions_ca.empty() ? dir + "ca.pem" : "file://" + fs::absolute(s.permissions_ca).string());
  props.emplace_back("dds.sec.access.builtin.Access-Permissions.governance", dir + "governance.p7s");
  props.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions", dir + "permissions_" + s.role + ".p7s");
  props.emplace_back("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
}

}  // namespace tribo::dds
