#pragma once
// PDO mappings (CiA 301): which objects a PDO carries, in order, each as index, sub-index and length in bits,
// written into the mapping objects 0x1600 (RPDO1), 0x1A00.. (TPDO1..) at set-up. tribo's bridge reads the
// mappings from its configuration (drive.rpdo1, drive.tpdo1, drive.tpdo2, as "6040:0:16,6071:0:16") and packs
// and unpacks the process data by them; the virtual drive accepts any mapping of the objects it has.
#include <array>
#include <cstdint>
#include <optional>
#include <string>

#include "tribo/drive/canopen.hpp"

namespace tribo::drive {

struct MapEntry {
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  std::uint8_t bits = 0;
  std::uint32_t encoded() const noexcept {
    return (static_cast<std::uint32_t>(index) << 16) | (static_cast<std::uint32_t>(sub) << 8) | bits;
  }
  static MapEntry decode(std::uint32_t v) noexcept {
    return MapEntry{static_cast<std::uint16_t>(v >> 16), static_cast<std::uint8_t>(v >> 8), static_cast<std::uint8_t>(v)};
  }
  bool operator==(const MapEntry& o) const noexcept { return encoded() == o.encoded(); }
};

struct PdoMap {
  std::array<MapEntry, 8> entries{};
  std::uint8_t count = 0;
  std::uint8_t bytes() const noexcept;
  bool contains(std::uint16_t index) const noexcept;
};

// The objects tribo exchanges cyclically, wherever they are mapped.
struct ProcessData {
  std::uint16_t controlword = 0;       // 0x6040
  std::uint16_t statusword = 0;        // 0x6041
  std::int16_t target_torque = 0;      // 0x6071, per mille
  std::int16_t torque_actual = 0;      // 0x6077, per mille
  std::int32_t position = 0;           // 0x6064, counts
  std::int32_t velocity = 0;           // 0x606C, counts/s
  std::int32_t simulated_friction = 0; // 0x2001, mN (tribo-virtual-drive only)
};

// The length in bits of an object tribo can map; 0 for one it cannot.
std::uint8_t mappable_bits(std::uint16_t index, std::uint8_t sub) noexcept;

// Setup. "6040:0:16,6071:0:16" (hexadecimal index, sub-index, bits) -> a mapping; nullopt and a message naming
// the entry when it is malformed, not an object tribo maps, of the wrong length, or longer than 8 bytes.
std::optional<PdoMap> parse_pdo_map(const std::string& text, std::string& error);
std::string to_string(const PdoMap& map);

// RT-safe. A PDO frame of `cob` carrying the mapped objects of `data`, little endian, in order.
CanFrame pack(const PdoMap& map, const ProcessData& data, std::uint32_t cob) noexcept;
// RT-safe. The mapped objects of a PDO frame into `data`; false unless its length is the mapping's.
bool unpack(const PdoMap& map, const CanFrame& frame, ProcessData& data) noexcept;

// tribo's default mapping.
PdoMap default_rpdo1() noexcept;   // controlword, target torque
PdoMap default_tpdo1() noexcept;   // statusword, position actual
PdoMap default_tpdo2() noexcept;   // velocity actual, torque actual
PdoMap simulated_friction_tpdo3() noexcept;  // 0x2001

}  // namespace tribo::drive
