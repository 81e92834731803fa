#pragma once
// CANopen (CiA 301) frames as tribo's drive bridge and virtual drive use them: NMT, SYNC, expedited SDO, and the
// COB-IDs of the PDOs (their contents follow the mappings of pdo.hpp). Multi-byte values are little endian, as
// CANopen has them. Pure and allocation-free.
#include <array>
#include <cstdint>
#include <optional>

namespace tribo::drive {

struct CanFrame {
  std::uint32_t id = 0;  // 11-bit COB-ID
  std::uint8_t dlc = 0;  // 0..8
  std::array<std::uint8_t, 8> data{};
};

// COB-IDs of the pre-defined connection set.
inline constexpr std::uint32_t kCobNmt = 0x000;
inline constexpr std::uint32_t kCobSync = 0x080;
constexpr std::uint32_t cob_emcy(std::uint8_t node) { return 0x080u + node; }
constexpr std::uint32_t cob_tpdo1(std::uint8_t node) { return 0x180u + node; }
constexpr std::uint32_t cob_rpdo1(std::uint8_t node) { return 0x200u + node; }
constexpr std::uint32_t cob_tpdo2(std::uint8_t node) { return 0x280u + node; }
constexpr std::uint32_t cob_tpdo3(std::uint8_t node) { return 0x380u + node; }
constexpr std::uint32_t cob_sdo_reply(std::uint8_t node) { return 0x580u + node; }    // server -> client
constexpr std::uint32_t cob_sdo_request(std::uint8_t node) { return 0x600u + node; }  // client -> server

enum class NmtCommand : std::uint8_t { start = 0x01, stop = 0x02, pre_operational = 0x80, reset_node = 0x81,
                                       reset_communication = 0x82 };

CanFrame nmt(NmtCommand command, std::uint8_t node) noexcept;  // node 0: all nodes
CanFrame sync() noexcept;

// Expedited SDO (up to 4 bytes).
CanFrame sdo_download(std::uint8_t node, std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                      std::uint8_t size) noexcept;
CanFrame sdo_upload(std::uint8_t node, std::uint16_t index, std::uint8_t sub) noexcept;

struct SdoRequest {  // as the server sees it
  bool download = false;  // false: upload (read)
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  std::uint32_t value = 0;
  std::uint8_t size = 0;
};
std::optional<SdoRequest> parse_sdo_request(const CanFrame& f, std::uint8_t node) noexcept;

struct SdoReply {  // as the client sees it
  enum class Kind { download_done, upload_data, abort } kind = Kind::abort;
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  std::uint32_t value = 0;  // upload data, or the abort code
  std::uint8_t size = 0;
};
std::optional<SdoReply> parse_sdo_reply(const CanFrame& f, std::uint8_t node) noexcept;
CanFrame sdo_download_done(std::uint8_t node, std::uint16_t index, std::uint8_t sub) noexcept;
CanFrame sdo_upload_data(std::uint8_t node, std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                         std::uint8_t size) noexcept;
CanFrame sdo_abort(std::uint8_t node, std::uint16_t index, std::uint8_t sub, std::uint32_t code) noexcept;

// SDO abort codes (CiA 301) that tribo uses.
inline constexpr std::uint32_t kAbortNoObject = 0x06020000;      // object does not exist
inline constexpr std::uint32_t kAbortValueRange = 0x06090030;    // value range exceeded
inline constexpr std::uint32_t kAbortCommand = 0x05040001;       // command specifier not valid
inline constexpr std::uint32_t kAbortMapping = 0x06040041;       // object cannot be mapped to the PDO

}  // namespace tribo::drive
