// The MCAP writer (monitor/mcap_writer.hpp) against the specification: a file it writes is read back here by an
// independent parser of the records, every offset, index and CRC checked. (The reference reader, @mcap/core, reads
// a live run's record.mcap in tests/integration.)
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "tribo/monitor/mcap_writer.hpp"

namespace fs = std::filesystem;
using tribo::mcap::crc32;
using tribo::mcap::Writer;

namespace {

std::vector<std::uint8_t> read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Little-endian reads at an offset of a byte buffer.
struct Cursor {
  const std::vector<std::uint8_t>& b;
  std::size_t at;
  std::uint64_t le(int n) {
    if (at + static_cast<std::size_t>(n) > b.size()) throw std::out_of_range("read past the end");
    std::uint64_t v = 0;
    for (int i = 0; i < n; ++i) v |= static_cast<std::uint64_t>(b[at + static_cast<std::size_t>(i)]) << (8 * i);
    at += static_cast<std::size_t>(n);
    return v;
  }
  std::string str() {
    const auto n = static_cast<std::size_t>(le(4));
    std::string s(reinterpret_cast<const char*>(b.data() + at), n);
    at += n;
    return s;
  }
};

struct Record {
  std::uint8_t op;
  std::size_t start;          // of the opcode
  std::size_t content;        // of the content
  std::uint64_t length;       // of the content
  std::size_t end() const { return content + static_cast<std::size_t>(length); }
};

Record record_at(const std::vector<std::uint8_t>& b, std::size_t at) {
  Cursor c{b, at};
  const auto op = static_cast<std::uint8_t>(c.le(1));
  const std::uint64_t len = c.le(8);
  return Record{op, at, c.at, len};
}

fs::path temp_file(const std::string& name) { return fs::temp_directory_path() / (name + std::to_string(::getpid())); }

}  // namespace

TEST(Crc32, IsTheIeeeCrcAndRunsIncrementally) {
  const char* text = "123456789";
  EXPECT_EQ(crc32(text, 9), 0xCBF43926U);
  EXPECT_EQ(crc32(text + 4, 5, crc32(text, 4)), 0xCBF43926U);
  EXPECT_EQ(crc32(text, 0), 0U);
}

TEST(McapWriter, AFileOfSeveralChunksHasEveryIndexOffsetAndCrcRight) {
  const fs::path path = temp_file("tribo_mcap_");
  constexpr int kMessages = 2500;
  {
    Writer w(path.string(), 4096);
    const std::uint16_t schema = w.add_schema("tribo::msg::Sample", "omgidl", "struct Sample { long k; };");
    const std::uint16_t a = w.add_channel(schema, "tribo/a", "cdr", {{"kind", "state"}});
    const std::uint16_t b = w.add_channel(schema, "tribo/b", "cdr");
    ASSERT_EQ(a, 1);
    ASSERT_EQ(b, 2);
    for (int k = 0; k < kMessages; ++k) {
      const std::uint32_t payload = static_cast<std::uint32_t>(k);
      w.write(k % 3 == 0 ? b : a, static_cast<std::uint32_t>(k), 1000 + 10ULL * static_cast<std::uint64_t>(k),
              1000 + 10ULL * static_cast<std::uint64_t>(k), &payload, sizeof payload);
    }
    EXPECT_EQ(w.messages(), static_cast<std::uint64_t>(kMessages));
    w.close();
    EXPECT_THROW(w.write(a, 0, 0, 0, nullptr, 0), std::logic_error);
  }
  const auto f = read_file(path);
  fs::remove(path);
  const std::uint8_t magic[] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};
  ASSERT_GT(f.size(), 16U);
  ASSERT_EQ(std::memcmp(f.data(), magic, 8), 0);
  ASSERT_EQ(std::memcmp(f.data() + f.size() - 8, magic, 8), 0);

  // The data section, record by record: Header, then chunks each followed by its message indexes, then DataEnd.
  std::size_t at = 8;
  Record r = record_at(f, at);
  ASSERT_EQ(r.op, 0x01) << "the Header comes first";
  at = r.end();
  std::map<std::size_t, Record> chunks;  // by offset
  std::size_t data_end = 0;
  while (data_end == 0) {
    r = record_at(f, at);
    ASSERT_TRUE(r.op == 0x06 || r.op == 0x07 || r.op == 0x0F) << "unexpected opcode " << int(r.op) << " at " << at;
    if (r.op == 0x06) chunks.emplace(at, r);
    if (r.op == 0x0F) data_end = at;
    at = r.end();
  }
  EXPECT_GE(chunks.size(), 3U) << "4 KiB chunks for about 80 KiB of messages";
  Cursor de{f, record_at(f, data_end).content};
  EXPECT_EQ(de.le(4), crc32(f.data(), data_end)) << "DataEnd's CRC covers every byte before it";

  // The Footer, then the summary it points to.
  const Record footer = record_at(f, f.size() - 8 - 29);
  ASSERT_EQ(footer.op, 0x02);
  ASSERT_EQ(footer.length, 20U);
  Cursor fc{f, footer.content};
  const std::size_t summary_start = fc.le(8), summary_offset_start = fc.le(8);
  const std::uint32_t summary_crc = static_cast<std::uint32_t>(fc.le(4));
  EXPECT_EQ(summary_start, at) << "the summary follows DataEnd";
  EXPECT_EQ(summary_crc, crc32(f.data() + summary_start, footer.content + 16 - summary_start));

  std::map<std::uint8_t, std::pair<std::size_t, std::size_t>> groups;  // opcode -> [start, end) seen
  std::vector<Record> chunk_indexes;
  std::map<std::uint16_t, std::uint64_t> counts;
  std::uint64_t message_count = 0;
  for (at = summary_start; at < summary_offset_start; at = r.end()) {
    r = record_at(f, at);
    auto [it, fresh] = groups.emplace(r.op, std::make_pair(at, r.end()));
    if (!fresh) {
      EXPECT_EQ(it->second.second, at) << "records of one opcode are grouped";
      it->second.second = r.end();
    }
    if (r.op == 0x08) chunk_indexes.push_back(r);
    if (r.op == 0x0B) {
      Cursor s{f, r.content};
      message_count = s.le(8);
      EXPECT_EQ(s.le(2), 1U) << "schemas";
      EXPECT_EQ(s.le(4), 2U) << "channels";
      s.le(4);
      s.le(4);
      EXPECT_EQ(s.le(4), chunks.size()) << "chunks";
      EXPECT_EQ(s.le(8), 1000U) << "first log time";
      EXPECT_EQ(s.le(8), 1000U + 10U * (kMessages - 1)) << "last log time";
      const std::size_t map_bytes = s.le(4);
      const std::size_t end = s.at + map_bytes;
      while (s.at < end) {
        const auto ch = static_cast<std::uint16_t>(s.le(2));
        counts[ch] = s.le(8);
      }
    }
  }
  EXPECT_EQ(message_count, static_cast<std::uint64_t>(kMessages));
  EXPECT_EQ(counts[2], static_cast<std::uint64_t>((kMessages + 2) / 3));
  EXPECT_EQ(counts[1] + counts[2], static_cast<std::uint64_t>(kMessages));
  for (std::uint8_t op : {0x03, 0x04, 0x0B, 0x08}) EXPECT_TRUE(groups.count(op)) << "summary group " << int(op);

  // Each Summary Offset names its group exactly.
  std::size_t offsets = 0;
  for (at = summary_offset_start; at < footer.start; at = r.end(), ++offsets) {
    r = record_at(f, at);
    ASSERT_EQ(r.op, 0x0E);
    Cursor so{f, r.content};
    const auto op = static_cast<std::uint8_t>(so.le(1));
    const std::size_t start = so.le(8), length = so.le(8);
    ASSERT_TRUE(groups.count(op));
    EXPECT_EQ(start, groups[op].first);
    EXPECT_EQ(start + length, groups[op].second);
  }
  EXPECT_EQ(offsets, groups.size());

  // Every chunk index points at its chunk; the chunk's CRC holds; every message index entry points at a message
  // of that channel and time inside it; together they hold every message once, its payload intact.
  ASSERT_EQ(chunk_indexes.size(), chunks.size());
  std::vector<int> seen(kMessages, 0);
  for (const Record& ci : chunk_indexes) {
    Cursor c{f, ci.content};
    const std::uint64_t start_time = c.le(8), end_time = c.le(8), offset = c.le(8), length = c.le(8);
    ASSERT_TRUE(chunks.count(offset)) << "a chunk index points at a chunk";
    const Record& chunk = chunks.at(offset);
    EXPECT_EQ(chunk.end() - chunk.start, length);
    std::map<std::uint16_t, std::uint64_t> mi_offsets;
    const std::size_t map_bytes = c.le(4);
    const std::size_t map_end = c.at + map_bytes;
    while (c.at < map_end) {
      const auto ch = static_cast<std::uint16_t>(c.le(2));
      mi_offsets[ch] = c.le(8);
    }
    const std::uint64_t mi_length = c.le(8);
    EXPECT_EQ(c.str(), "");
    const std::uint64_t compressed = c.le(8), uncompressed = c.le(8);
    Cursor k{f, chunk.content};
    EXPECT_EQ(k.le(8), start_time);
    EXPECT_EQ(k.le(8), end_time);
    EXPECT_EQ(k.le(8), uncompressed);
    const std::uint32_t records_crc = static_cast<std::uint32_t>(k.le(4));
    EXPECT_EQ(k.str(), "") << "uncompressed";
    EXPECT_EQ(k.le(8), compressed);
    const std::size_t records = k.at;
    EXPECT_EQ(records_crc, crc32(f.data() + records, compressed));
    std::size_t mi_total = 0;
    for (const auto& [ch, mi_at] : mi_offsets) {
      const Record mi = record_at(f, mi_at);
      ASSERT_EQ(mi.op, 0x07);
      mi_total += mi.end() - mi.start;
      Cursor m{f, mi.content};
      EXPECT_EQ(m.le(2), ch);
      const std::size_t entry_bytes = m.le(4);
      const std::size_t entries_end = m.at + entry_bytes;
      while (m.at < entries_end) {
        const std::uint64_t t = m.le(8), in_chunk = m.le(8);
        const Record msg = record_at(f, records + in_chunk);
        ASSERT_EQ(msg.op, 0x05);
        Cursor mc{f, msg.content};
        EXPECT_EQ(mc.le(2), ch);
        const auto seq = static_cast<std::size_t>(mc.le(4));
        EXPECT_EQ(mc.le(8), t);
        EXPECT_EQ(mc.le(8), t);
        ASSERT_EQ(msg.length, 2U + 4 + 8 + 8 + 4);
        ASSERT_LT(seq, seen.size());
        EXPECT_EQ(mc.le(4), seq) << "the payload as written";
        EXPECT_EQ(t, 1000U + 10U * seq);
        ++seen[seq];
      }
    }
    EXPECT_EQ(mi_total, mi_length);
  }
  for (int k = 0; k < kMessages; ++k) ASSERT_EQ(seen[static_cast<std::size_t>(k)], 1) << "message " << k;
}

TEST(McapWriter, RefusesAMessageOnAChannelNeverAddedAndAPathItCannotCreate) {
  const fs::path path = temp_file("tribo_mcap_bad_");
  Writer w(path.string());
  const std::uint32_t x = 1;
  EXPECT_THROW(w.write(1, 0, 0, 0, &x, sizeof x), std::logic_error);
  EXPECT_THROW(w.add_channel(3, "t", "cdr"), std::logic_error);
  w.close();
  fs::remove(path);
  EXPECT_THROW(Writer("/nonexistent-dir/x.mcap"), std::runtime_error);
}
