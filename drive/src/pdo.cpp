#include "tribo/drive/pdo.hpp"

#include <cstdio>
#include <sstream>

#include "tribo/drive/cia402.hpp"

namespace tribo::drive {
namespace {
PdoMap make(std::initializer_list<MapEntry> entries) {
  PdoMap m;
  for (const auto& e : entries) m.entries[m.count++] = e;
  return m;
}

// RT-safe: a mapped object's value as raw bits, and back.
std::uint32_t read_object(const ProcessData& d, std::uint16_t index) noexcept {
  switch (index) {
    case od::kControlword: return d.controlword;
    case od::kStatusword: return d.statusword;
    case od::kTargetTorque: return static_cast<std::uint16_t>(d.target_torque);
    case od::kTorqueActual: return static_cast<std::uint16_t>(d.torque_actual);
    case od::kPositionActual: return static_cast<std::uint32_t>(d.position);
    case od::kVelocityActual: return static_cast<std::uint32_t>(d.velocity);
    case od::kSimulatedFriction: return static_cast<std::uint32_t>(d.simulated_friction);
    default: return 0;
  }
}
void write_object(ProcessData& d, std::uint16_t index, std::uint32_t v) noexcept {
  switch (index) {
    case od::kControlword: d.controlword = static_cast<std::uint16_t>(v); break;
    case od::kStatusword: d.statusword = static_cast<std::uint16_t>(v); break;
    case od::kTargetTorque: d.target_torque = static_cast<std::int16_t>(v); break;
    case od::kTorqueActual: d.torque_actual = static_cast<std::int16_t>(v); break;
    case od::kPositionActual: d.position = static_cast<std::int32_t>(v); break;
    case od::kVelocityActual: d.velocity = static_cast<std::int32_t>(v); break;
    case od::kSimulatedFriction: d.simulated_friction = static_cast<std::int32_t>(v); break;
    default: break;
  }
}
}  // namespace

std::uint8_t PdoMap::bytes() const noexcept {
  unsigned bits = 0;
  for (std::uint8_t i = 0; i < count; ++i) bits += entries[i].bits;
  return static_cast<std::uint8_t>(bits / 8);
}

bool PdoMap::contains(std::uint16_t index) const noexcept {
  for (std::uint8_t i = 0; i < count; ++i) {
    if (entries[i].index == index) return true;
  }
  return false;
}

std::uint8_t mappable_bits(std::uint16_t index, std::uint8_t sub) noexcept {
  if (sub != 0) return 0;
  switch (index) {
    case od::kControlword:
    case od::kStatusword:
    case od::kTargetTorque:
    case od::kTorqueActual: return 16;
    case od::kPositionActual:
    case od::kVelocityActual:
    case od::kSimulatedFriction: return 32;
    default: return 0;
  }
}

std::optional<PdoMap> parse_pdo_map(const std::string& text, std::string& error) {
  PdoMap map;
  std::stringstream ss(text);
  std::string item;
  unsigned bits = 0;
  while (std::getline(ss, item, ',')) {
    unsigned index = 0, sub = 0, len = 0;
    char tail = 0;
    if (std::sscanf(item.c_str(), " %x:%u:%u %c", &index, &sub, &len, &tail) != 3 || index > 0xFFFF || sub > 0xFF) {
      error = "'" + item + "' is not index:sub:bits (e.g. 6040:0:16)";
      return std::nullopt;
    }
    const std::uint8_t want = mappable_bits(static_cast<std::uint16_t>(index), static_cast<std::uint8_t>(sub));
    if (want == 0) {
      error = "'" + item + "': tribo maps only 6040, 6041, 6064, 606C, 6071, 6077 (and 2001 of its virtual drive)";
      return std::nullopt;
    }
    if (len != want) {
      error = "'" + item + "': that object is " + std::to_string(want) + " bits";
      return std::nullopt;
    }
    if (map.count == map.entries.size() || (bits += len) > 64) {
      error = "'" + text + "': a PDO carries at most 8 bytes";
      return std::nullopt;
    }
    map.entries[map.count++] = MapEntry{static_cast<std::uint16_t>(index), static_cast<std::uint8_t>(sub),
                                        static_cast<std::uint8_t>(len)};
  }
  return map;
}

std::string to_string(const PdoMap& map) {
  std::string out;
  for (std::uint8_t i = 0; i < map.count; ++i) {
    char buf[24];
    std::snprintf(buf, sizeof buf, "%s%04X:%u:%u", i ? "," : "", map.entries[i].index, map.entries[i].sub,
                  map.entries[i].bits);
    out += buf;
  }
  return out;
}

// RT-safe.
CanFrame pack(const PdoMap& map, const ProcessData& data, std::uint32_t cob) noexcept {
  CanFrame f;
  f.id = cob;
  std::size_t at = 0;
  for (std::uint8_t i = 0; i < map.count; ++i) {
    const std::uint32_t v = read_object(data, map.entries[i].index);
    for (unsigned b = 0; b < map.entries[i].bits / 8u && at < f.data.size(); ++b) {
      f.data[at++] = static_cast<std::uint8_t>(v >> (8 * b));
    }
  }
  f.dlc = static_cast<std::uint8_t>(at);
  return f;
}

// RT-safe.
bool unpack(const PdoMap& map, const CanFrame& f, ProcessData& data) noexcept {
  if (f.dlc != map.bytes()) return false;
  std::size_t at = 0;
  for (std::uint8_t i = 0; i < map.count; ++i) {
    std::uint32_t v = 0;
    for (unsigned b = 0; b < map.entries[i].bits / 8u; ++b) v |= static_cast<std::uint32_t>(f.data[at++]) << (8 * b);
    write_object(data, map.entries[i].index, v);
  }
  return true;
}

PdoMap default_rpdo1() noexcept { return make({{od::kControlword, 0, 16}, {od::kTargetTorque, 0, 16}}); }
PdoMap default_tpdo1() noexcept { return make({{od::kStatusword, 0, 16}, {od::kPositionActual, 0, 32}}); }
PdoMap default_tpdo2() noexcept { return make({{od::kVelocityActual, 0, 32}, {od::kTorqueActual, 0, 16}}); }
PdoMap simulated_friction_tpdo3() noexcept { return make({{od::kSimulatedFriction, 0, 32}}); }

}  // namespace tribo::drive
