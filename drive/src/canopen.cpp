#include "tribo/drive/canopen.hpp"

namespace tribo::drive {
namespace {
void put16(CanFrame& f, int at, std::uint16_t v) {
  f.data[at] = static_cast<std::uint8_t>(v);
  f.data[at + 1] = static_cast<std::uint8_t>(v >> 8);
}
void put32(CanFrame& f, int at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) f.data[at + i] = static_cast<std::uint8_t>(v >> (8 * i));
}
std::uint16_t get16(const CanFrame& f, int at) {
  return static_cast<std::uint16_t>(f.data[at] | (f.data[at + 1] << 8));
}
std::uint32_t get32(const CanFrame& f, int at) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(f.data[at + i]) << (8 * i);
  return v;
}
CanFrame sdo_frame(std::uint32_t cob, std::uint8_t command, std::uint16_t index, std::uint8_t sub) {
  CanFrame f;
  f.id = cob;
  f.dlc = 8;
  f.data[0] = command;
  put16(f, 1, index);
  f.data[3] = sub;
  return f;
}
}  // namespace

CanFrame nmt(NmtCommand command, std::uint8_t node) noexcept {
  CanFrame f;
  f.id = kCobNmt;
  f.dlc = 2;
  f.data[0] = static_cast<std::uint8_t>(command);
  f.data[1] = node;
  return f;
}

CanFrame sync() noexcept {
  CanFrame f;
  f.id = kCobSync;
  return f;
}

// Initiate download, expedited, size indicated: ccs 1, n = 4 - size, e = 1, s = 1.
CanFrame sdo_download(std::uint8_t node, std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                      std::uint8_t size) noexcept {
  const auto n = static_cast<std::uint8_t>((4 - size) & 0x3);
  CanFrame f = sdo_frame(cob_sdo_request(node), static_cast<std::uint8_t>(0x23 | (n << 2)), index, sub);
  put32(f, 4, value);
  return f;
}

CanFrame sdo_upload(std::uint8_t node, std::uint16_t index, std::uint8_t sub) noexcept {
  return sdo_frame(cob_sdo_request(node), 0x40, index, sub);
}

std::optional<SdoRequest> parse_sdo_request(const CanFrame& f, std::uint8_t node) noexcept {
  if (f.id != cob_sdo_request(node) || f.dlc != 8) return std::nullopt;
  SdoRequest r;
  r.index = get16(f, 1);
  r.sub = f.data[3];
  const std::uint8_t ccs = f.data[0] >> 5;
  if (ccs == 2) return r;  // upload request
  if (ccs != 1 || (f.data[0] & 0x02) == 0) return std::nullopt;  // only expedited downloads
  r.download = true;
  r.size = (f.data[0] & 0x01) ? static_cast<std::uint8_t>(4 - ((f.data[0] >> 2) & 0x3)) : 4;
  r.value = get32(f, 4);
  if (r.size < 4) r.value &= (1u << (8 * r.size)) - 1u;
  return r;
}

std::optional<SdoReply> parse_sdo_reply(const CanFrame& f, std::uint8_t node) noexcept {
  if (f.id != cob_sdo_reply(node) || f.dlc != 8) return std::nullopt;
  SdoReply r;
  r.index = get16(f, 1);
  r.sub = f.data[3];
  const std::uint8_t scs = f.data[0] >> 5;
  if (scs == 3) {
    r.kind = SdoReply::Kind::download_done;
  } else if (scs == 2 && (f.data[0] & 0x02)) {
    r.kind = SdoReply::Kind::upload_data;
    r.size = (f.data[0] & 0x01) ? static_cast<std::uint8_t>(4 - ((f.data[0] >> 2) & 0x3)) : 4;
    r.value = get32(f, 4);
    if (r.size < 4) r.value &= (1u << (8 * r.size)) - 1u;
  } else if (f.data[0] == 0x80) {
    r.kind = SdoReply::Kind::abort;
    r.value = get32(f, 4);
  } else {
    return std::nullopt;
  }
  return r;
}

CanFrame sdo_download_done(std::uint8_t node, std::uint16_t index, std::uint8_t sub) noexcept {
  return sdo_frame(cob_sdo_reply(node), 0x60, index, sub);
}

CanFrame sdo_upload_data(std::uint8_t node, std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                         std::uint8_t size) noexcept {
  const auto n = static_cast<std::uint8_t>((4 - size) & 0x3);
  CanFrame f = sdo_frame(cob_sdo_reply(node), static_cast<std::uint8_t>(0x43 | (n << 2)), index, sub);
  put32(f, 4, value);
  return f;
}

CanFrame sdo_abort(std::uint8_t node, std::uint16_t index, std::uint8_t sub, std::uint32_t code) noexcept {
  CanFrame f = sdo_frame(cob_sdo_reply(node), 0x80, index, sub);
  put32(f, 4, code);
  return f;
}

}  // namespace tribo::drive
