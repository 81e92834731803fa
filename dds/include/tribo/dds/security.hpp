#pragma once
// DDS-Security for tribo (Fast DDS 2.9's builtin plugins: PKI-DH authentication, Access-Permissions, AES-GCM-GMAC).
// A key directory (`tribo keys init DIR`) holds a CA, one identity per role and the signed governance and
// permissions documents; each process runs as one role (--secure DIR, --role to override). Setup only: every
// function may allocate and throws std::runtime_error saying what to fix.
#include <string>
#include <vector>

#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>

namespace tribo::dds {

// The roles and what each may publish and subscribe (the permissions documents are made from this table).
struct RoleGrant {
  const char* role;
  const char* meaning;
  std::vector<const char*> publish;
  std::vector<const char*> subscribe;
};
const std::vector<RoleGrant>& role_grants();

struct Security {
  std::string dir;   // empty: no security
  std::string role;  // one of role_grants()
  std::string permissions_ca;  // the CA the documents are checked against; empty: dir/ca.pem (tests of forgeries)
  bool enabled() const { return !dir.empty(); }
};

// Writes a CA, an identity per role, governance.xml/.p7s and permissions_<role>.xml/.p7s into dir (with the
// openssl command). Refuses a directory that already holds a CA. protection: "encrypt" (AES-GCM: confidential and
// authentic) or "sign" (every RTPS message signed with GMAC: authentic, readable on the wire).
void init_keys(const std::string& dir, int days, const std::string& protection = "encrypt");

// Checks the role's artefacts before a participant is created (the participant itself only says "initialization
// error"): every file present; the identity and both documents signed by the CA; the identity's subject is the
// one its permissions grant; the certificates within their validity dates.
void check_keys(const Security& security);

// Adds the security plugin properties for the role to a participant's QoS (after check_keys()).
void apply_security(const Security& security, eprosima::fastdds::dds::DomainParticipantQos& qos);

}  // namespace tribo::dds
