#pragma once
// An MCAP writer (https://mcap.dev/spec, major version 0), written from the specification: Debian 12 has no MCAP
// library. What it writes:
//
//   <magic><Header><Data: Chunk, its Message Indexes, ... , DataEnd><Summary><Summary Offsets><Footer><magic>
//
// - Every Schema, Channel and Message record goes into a Chunk (uncompressed, with the CRC-32 of its records); a
//   chunk is closed once its records pass chunk_size, and a Message Index record per channel follows it (each
//   message's log time and offset in the chunk), so a reader can seek by time and topic.
// - The summary section repeats every Schema and Channel, then one Statistics record (counts per channel, first
//   and last log time), then a Chunk Index per chunk, grouped by opcode; a Summary Offset record per group follows.
// - DataEnd carries the CRC-32 of every byte before it; the Footer the CRC-32 of the summary and summary offset
//   sections and of its own first two fields, as the specification asks.
// Integers are little-endian. Not real-time: the monitor calls it from its recording thread. Not thread-safe.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

namespace tribo::mcap {

// CRC-32 (IEEE 802.3, reflected, as zlib's crc32): crc32("123456789") = 0xCBF43926. Pass the previous result to
// continue a running CRC.
std::uint32_t crc32(const void* data, std::size_t size, std::uint32_t crc = 0) noexcept;

class Writer {
 public:
  // Creates `path` and writes the magic and the Header. Throws std::runtime_error with the path and the reason.
  explicit Writer(const std::string& path, std::size_t chunk_size = 1 << 20, std::string library = "tribo");
  ~Writer();  // close(), errors swallowed (call close() to see them)
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  // Schema and channel ids count from 1. Throws std::logic_error after close().
  std::uint16_t add_schema(const std::string& name, const std::string& encoding, const std::string& data);
  std::uint16_t add_channel(std::uint16_t schema_id, const std::string& topic, const std::string& message_encoding,
                            const std::map<std::string, std::string>& metadata = {});
  // One message; times in ns (log_time: when recorded; publish_time: when published, or log_time).
  void write(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time_ns,
             std::uint64_t publish_time_ns, const void* data, std::size_t size);

  // Writes the last chunk, DataEnd, the summary, the summary offsets, the Footer and the magic, and closes the
  // file. Throws std::runtime_error if a write failed. Idempotent.
  void close();

  std::uint64_t messages() const { return message_count_; }

 private:
  struct SchemaRecord {
    std::uint16_t id;
    std::string name, encoding, data;
  };
  struct ChannelRecord {
    std::uint16_t id, schema_id;
    std::string topic, encoding;
    std::map<std::string, std::string> metadata;
  };
  struct ChunkIndex {
    std::uint64_t start_time, end_time, offset, length, message_index_length, records_size;
    std::map<std::uint16_t, std::uint64_t> message_index_offsets;
  };

  void flush_chunk();
  // Appends to the file, keeping the running CRC of the data section while it is open.
  void emit(const std::vector<std::uint8_t>& bytes);
  void emit(const void* data, std::size_t size);

  std::FILE* file_ = nullptr;
  std::string path_;
  std::size_t chunk_size_;
  bool closed_ = false;
  bool failed_ = false;
  std::uint64_t offset_ = 0;      // bytes written so far
  std::uint32_t data_crc_ = 0;    // of every byte written before DataEnd
  std::vector<SchemaRecord> schemas_;
  std::vector<ChannelRecord> channels_;
  // The open chunk: its records, its time range and, per channel, each message's (log time, offset in records).
  std::vector<std::uint8_t> chunk_;
  std::uint64_t chunk_start_ = 0, chunk_end_ = 0;
  bool chunk_has_messages_ = false;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_index_;
  std::vector<ChunkIndex> chunks_;
  std::map<std::uint16_t, std::uint64_t> channel_counts_;
  std::uint64_t message_count_ = 0, first_time_ = 0, last_time_ = 0;
};

}  // namespace tribo::mcap
