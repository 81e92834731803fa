#include "tribo/monitor/mcap_writer.hpp"

#include <zlib.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace tribo::mcap {
namespace {

constexpr std::uint8_t kMagic[] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};
enum Op : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kStatistics = 0x0B,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

// The specification's serialization: little-endian integers, strings and arrays with a uint32 byte length.
class Bytes {
 public:
  Bytes& u8(std::uint8_t v) {
    b_.push_back(v);
    return *this;
  }
  Bytes& u16(std::uint16_t v) { return le(v, 2); }
  Bytes& u32(std::uint32_t v) { return le(v, 4); }
  Bytes& u64(std::uint64_t v) { return le(v, 8); }
  Bytes& str(const std::string& s) {
    u32(static_cast<std::uint32_t>(s.size()));
    return raw(s.data(), s.size());
  }
  Bytes& raw(const void* p, std::size_t n) {
    const auto* c = static_cast<const std::uint8_t*>(p);
    b_.insert(b_.end(), c, c + n);
    return *this;
  }
  Bytes& raw(const std::vector<std::uint8_t>& v) { return raw(v.data(), v.size()); }
  // A nested length-prefixed part (Array, Map): its content built by f.
  template <typename F>
  Bytes& prefixed32(F f) {
    Bytes inner;
    f(inner);
    u32(static_cast<std::uint32_t>(inner.size()));
    return raw(inner.b_);
  }
  std::size_t size() const { return b_.size(); }
  const std::vector<std::uint8_t>& bytes() const { return b_; }

 private:
  Bytes& le(std::uint64_t v, int n) {
    for (int i = 0; i < n; ++i) b_.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
    return *this;
  }
  std::vector<std::uint8_t> b_;
};

// <opcode><uint64 content length><content>
std::vector<std::uint8_t> record(Op op, const Bytes& content) {
  Bytes r;
  r.u8(op).u64(content.size()).raw(content.bytes());
  return r.bytes();
}

Bytes schema_content(std::uint16_t id, const std::string& name, const std::string& encoding, const std::string& data) {
  Bytes c;
  c.u16(id).str(name).str(encoding).str(data);  // data: uint32 length-prefixed bytes, as a string is
  return c;
}

Bytes channel_content(std::uint16_t id, std::uint16_t schema_id, const std::string& topic, const std::string& encoding,
                      const std::map<std::string, std::string>& metadata) {
  Bytes c;
  c.u16(id).u16(schema_id).str(topic).str(encoding).prefixed32([&](Bytes& m) {
    for (const auto& [k, v] : metadata) m.str(k).str(v);
  });
  return c;
}

}  // namespace

// zlib's: its braided CRC is some five times the speed of a byte-wise table (the monitor checksums every byte it
// records twice, for its chunk and for the data section).
std::uint32_t crc32(const void* data, std::size_t size, std::uint32_t crc) noexcept {
  const auto* p = static_cast<const Bytef*>(data);
  uLong c = crc;
  for (std::size_t done = 0; done < size;) {  // zlib takes a uInt length
    const auto n = static_cast<uInt>(std::min<std::size_t>(size - done, 1u << 30));
    c = ::crc32(c, p + done, n);
    done += n;
  }
  return static_cast<std::uint32_t>(c);
}

Writer::Writer(const std::string& path, std::size_t chunk_size, std::string library)
    : path_(path), chunk_size_(chunk_size) {
  file_ = std::fopen(path.c_str(), "wb");
  if (file_ == nullptr) throw std::runtime_error(path + ": cannot create: " + std::strerror(errno));
  emit(std::vector<std::uint8_t>(std::begin(kMagic), std::end(kMagic)));
  Bytes header;
  header.str("").str(library);  // no well-known profile: tribo's own CDR types
  emit(record(kHeader, header));
}

Writer::~Writer() {
  try {
    close();
  } catch (const std::exception&) {
  }
}

void Writer::emit(const std::vector<std::uint8_t>& bytes) { emit(bytes.data(), bytes.size()); }

void Writer::emit(const void* data, std::size_t size) {
  if (std::fwrite(data, 1, size, file_) != size) failed_ = true;
  data_crc_ = crc32(data, size, data_crc_);
  offset_ += size;
}

std::uint16_t Writer::add_schema(const std::string& name, const std::string& encoding, const std::string& data) {
  if (closed_) throw std::logic_error("mcap: add_schema after close");
  const auto id = static_cast<std::uint16_t>(schemas_.size() + 1);
  schemas_.push_back({id, name, encoding, data});
  const auto r = record(kSchema, schema_content(id, name, encoding, data));
  chunk_.insert(chunk_.end(), r.begin(), r.end());
  return id;
}

std::uint16_t Writer::add_channel(std::uint16_t schema_id, const std::string& topic, const std::string& encoding,
                                  const std::map<std::string, std::string>& metadata) {
  if (closed_) throw std::logic_error("mcap: add_channel after close");
  if (schema_id > schemas_.size()) throw std::logic_error("mcap: channel of an unknown schema");
  const auto id = static_cast<std::uint16_t>(channels_.size() + 1);
  channels_.push_back({id, schema_id, topic, encoding, metadata});
  const auto r = record(kChannel, channel_content(id, schema_id, topic, encoding, metadata));
  chunk_.insert(chunk_.end(), r.begin(), r.end());
  return id;
}

void Writer::write(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time_ns,
                   std::uint64_t publish_time_ns, const void* data, std::size_t size) {
  if (closed_) throw std::logic_error("mcap: write after close");
  if (channel_id == 0 || channel_id > channels_.size()) throw std::logic_error("mcap: message on an unknown channel");
  chunk_index_[channel_id].emplace_back(log_time_ns, chunk_.size());
  // The Message record straight into the chunk: <op><length><channel><sequence><log time><publish time><data>.
  Bytes head;
  head.u8(kMessage).u64(2 + 4 + 8 + 8 + size).u16(channel_id).u32(sequence).u64(log_time_ns).u64(publish_time_ns);
  chunk_.insert(chunk_.end(), head.bytes().begin(), head.bytes().end());
  const auto* bytes = static_cast<const std::uint8_t*>(data);
  chunk_.insert(chunk_.end(), bytes, bytes + size);
  if (!chunk_has_messages_ || log_time_ns < chunk_start_) chunk_start_ = log_time_ns;
  if (!chunk_has_messages_ || log_time_ns > chunk_end_) chunk_end_ = log_time_ns;
  chunk_has_messages_ = true;
  if (message_count_ == 0 || log_time_ns < first_time_) first_time_ = log_time_ns;
  if (message_count_ == 0 || log_time_ns > last_time_) last_time_ = log_time_ns;
  ++message_count_;
  ++channel_counts_[channel_id];
  if (chunk_.size() >= chunk_size_) flush_chunk();
}

void Writer::flush_chunk() {
  if (chunk_.empty()) return;
  ChunkIndex index{};
  index.start_time = chunk_has_messages_ ? chunk_start_ : 0;
  index.end_time = chunk_has_messages_ ? chunk_end_ : 0;
  index.offset = offset_;
  index.records_size = chunk_.size();
  // The Chunk record: its fields, then the records as they are (no copy of them).
  Bytes c;
  c.u64(index.start_time).u64(index.end_time).u64(chunk_.size()).u32(crc32(chunk_.data(), chunk_.size()));
  c.str("");  // no compression
  c.u64(chunk_.size());
  Bytes head;
  head.u8(kChunk).u64(c.size() + chunk_.size()).raw(c.bytes());
  emit(head.bytes());
  emit(chunk_.data(), chunk_.size());
  index.length = head.size() + chunk_.size();
  const std::uint64_t indexes_start = offset_;
  for (const auto& [channel, entries] : chunk_index_) {
    index.message_index_offsets[channel] = offset_;
    Bytes mi;
    mi.u16(channel).prefixed32([&](Bytes& a) {
      for (const auto& [t, at] : entries) a.u64(t).u64(at);
    });
    emit(record(kMessageIndex, mi));
  }
  index.message_index_length = offset_ - indexes_start;
  chunks_.push_back(std::move(index));
  chunk_.clear();
  chunk_index_.clear();
  chunk_has_messages_ = false;
}

void Writer::close() {
  if (closed_) return;
  closed_ = true;
  flush_chunk();
  Bytes end;
  end.u32(data_crc_);
  emit(record(kDataEnd, end));

  // The summary, grouped by opcode, each group's place noted for its Summary Offset record.
  const std::uint64_t summary_start = offset_;
  std::uint32_t summary_crc = 0;
  auto put = [&](const std::vector<std::uint8_t>& r) {
    summary_crc = crc32(r.data(), r.size(), summary_crc);
    emit(r);
  };
  struct Group {
    Op op;
    std::uint64_t start, length;
  };
  std::vector<Group> groups;
  auto group = [&](Op op, auto each) {
    const std::uint64_t start = offset_;
    each();
    if (offset_ > start) groups.push_back({op, start, offset_ - start});
  };
  group(kSchema, [&] {
    for (const auto& s : schemas_) put(record(kSchema, schema_content(s.id, s.name, s.encoding, s.data)));
  });
  group(kChannel, [&] {
    for (const auto& ch : channels_) {
      put(record(kChannel, channel_content(ch.id, ch.schema_id, ch.topic, ch.encoding, ch.metadata)));
    }
  });
  group(kStatistics, [&] {
    Bytes st;
    st.u64(message_count_).u16(static_cast<std::uint16_t>(schemas_.size()));
    st.u32(static_cast<std::uint32_t>(channels_.size())).u32(0).u32(0).u32(static_cast<std::uint32_t>(chunks_.size()));
    st.u64(message_count_ ? first_time_ : 0).u64(message_count_ ? last_time_ : 0);
    st.prefixed32([&](Bytes& m) {
      for (const auto& [ch, n] : channel_counts_) m.u16(ch).u64(n);
    });
    put(record(kStatistics, st));
  });
  group(kChunkIndex, [&] {
    for (const auto& ci : chunks_) {
      Bytes b;
      b.u64(ci.start_time).u64(ci.end_time).u64(ci.offset).u64(ci.length);
      b.prefixed32([&](Bytes& m) {
        for (const auto& [ch, at] : ci.message_index_offsets) m.u16(ch).u64(at);
      });
      b.u64(ci.message_index_length).str("").u64(ci.records_size).u64(ci.records_size);
      put(record(kChunkIndex, b));
    }
  });
  const std::uint64_t summary_offset_start = offset_;
  for (const auto& g : groups) {
    Bytes so;
    so.u8(g.op).u64(g.start).u64(g.length);
    put(record(kSummaryOffset, so));
  }
  // The Footer: its CRC covers the summary, the summary offsets and its own first two fields.
  Bytes footer;
  footer.u64(summary_start).u64(summary_offset_start);
  Bytes prefix;
  prefix.u8(kFooter).u64(20).u64(summary_start).u64(summary_offset_start);
  summary_crc = crc32(prefix.bytes().data(), prefix.size(), summary_crc);
  footer.u32(summary_crc);
  emit(record(kFooter, footer));
  emit(std::vector<std::uint8_t>(std::begin(kMagic), std::end(kMagic)));
  const bool flushed = std::fflush(file_) == 0;
  const bool closed = std::fclose(file_) == 0;
  file_ = nullptr;
  if (failed_ || !flushed || !closed) throw std::runtime_error(path_ + ": writing the MCAP file failed");
}

}  // namespace tribo::mcap
