#include "tribo/monitor/record.hpp"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <type_traits>
#include <variant>

namespace tribo::monitor {
namespace {

using Member = std::variant<double RecordRow::*, std::int64_t RecordRow::*, std::uint64_t RecordRow::*,
                            std::uint32_t RecordRow::*, bool RecordRow::*, Scheme RecordRow::*,
                            ControllerState RecordRow::*>;
enum class Unit { same, us };  // us: an integer of ns, written as us
struct Column {
  const char* name;
  Member member;
  Unit unit;
};

#define TRIBO_COLUMN(type, field, column, unit, init) \
  Column{#column, Member{static_cast<type RecordRow::*>(&RecordRow::field)}, Unit::unit},
const Column kColumns[] = {
    Column{"time_s", Member{&RecordRow::time_s}, Unit::same},
    TRIBO_TICK_FIELDS(TRIBO_COLUMN)
    TRIBO_AXIS_FIELDS(TRIBO_COLUMN)
};
#undef TRIBO_COLUMN
constexpr std::size_t kColumnCount = sizeof(kColumns) / sizeof(kColumns[0]);

// std::to_chars: the same text as printf's %.12g and %d (checked on 2 million doubles, NaN and infinities among
// them), at a quarter of the time; a monitor of four 16-axis machines writes 64 000 rows a second.
void format(const RecordRow& r, const Column& c, std::string& out) {
  char buf[64];
  char* const end = buf + sizeof buf;
  std::visit(
      [&](auto member) {
        using T = std::decay_t<decltype(r.*member)>;
        const T& v = r.*member;
        std::to_chars_result written{buf, std::errc()};
        if constexpr (std::is_enum_v<T>) {
          out += choice_names(T{})[static_cast<std::size_t>(v)];
          return;
        } else if constexpr (std::is_same_v<T, double>) {
          written = std::to_chars(buf, end, v, std::chars_format::general, 12);
        } else if constexpr (std::is_same_v<T, bool>) {
          written = std::to_chars(buf, end, v ? 1 : 0);
        } else if constexpr (std::is_signed_v<T>) {
          if (c.unit == Unit::us && v != kNotMeasuredNs) {
            written = std::to_chars(buf, end, static_cast<double>(v) * 1e-3, std::chars_format::general, 12);
          } else {
            written = std::to_chars(buf, end, static_cast<std::int64_t>(v));
          }
        } else {
          written = std::to_chars(buf, end, static_cast<std::uint64_t>(v));
        }
        out.append(buf, written.ptr);
      },
      c.member);
}

// A number as the writer wrote it. std::stod refuses what underflows (a subnormal such as 1e-308, which a
// friction that decays to nothing reaches and to_chars writes); the value strtod gives it is kept.
double parse_double(const std::string& cell, std::size_t& used) {
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(cell.c_str(), &end);
  used = static_cast<std::size_t>(end - cell.c_str());
  if (used == 0 || (errno == ERANGE && std::fabs(v) > 1.0)) throw std::invalid_argument(cell);
  return v;
}

void parse(RecordRow& r, const Column& c, const std::string& cell) {
  std::visit(
      [&](auto member) {
        using T = std::decay_t<decltype(r.*member)>;
        T& v = r.*member;
        std::size_t used = 0;
        if constexpr (std::is_enum_v<T>) {
          const auto names = choice_names(T{});
          std::size_t i = 0;
          while (i < names.size() && cell != names[i]) ++i;
          if (i == names.size()) throw std::invalid_argument(cell);
          v = static_cast<T>(i);
          used = cell.size();
        } else if constexpr (std::is_same_v<T, double>) {
          v = parse_double(cell, used);
        } else if constexpr (std::is_same_v<T, bool>) {
          if (cell != "0" && cell != "1") throw std::invalid_argument(cell);
          v = cell == "1";
          used = cell.size();
        } else if constexpr (std::is_signed_v<T>) {
          if (c.unit == Unit::us) {
            const double us = parse_double(cell, used);
            v = us == -1.0 ? kNotMeasuredNs : static_cast<T>(std::llround(us * 1e3));
          } else {
            v = static_cast<T>(std::stoll(cell, &used));
          }
        } else {
          v = static_cast<T>(std::stoull(cell, &used));
        }
        if (used != cell.size()) throw std::invalid_argument(cell);
      },
      c.member);
}

}  // namespace

std::string record_header() {
  std::string h;
  for (std::size_t i = 0; i < kColumnCount; ++i) h += std::string(i ? "," : "") + kColumns[i].name;
  return h;
}

std::size_t record_column(const std::string& name) {
  for (std::size_t i = 0; i < kColumnCount; ++i) {
    if (name == kColumns[i].name) return i + 1;
  }
  throw std::out_of_range("record has no column '" + name + "'");
}

RecordWriter::RecordWriter(const std::string& path) : file_(std::fopen(path.c_str(), "w")) {
  if (file_ == nullptr) throw std::runtime_error("cannot create record file '" + path + "'");
  std::fprintf(file_, "%s\n", record_header().c_str());
}

RecordWriter::~RecordWriter() {
  if (file_ != nullptr) std::fclose(file_);
}

void RecordWriter::write(const RecordRow& r) {
  std::string& line = line_;
  line.clear();
  for (std::size_t i = 0; i < kColumnCount; ++i) {
    if (i) line += ',';
    format(r, kColumns[i], line);
  }
  line += '\n';
  std::fwrite(line.data(), 1, line.size(), file_);
  ++rows_;
}

void RecordWriter::flush() { std::fflush(file_); }

std::vector<RecordRow> read_record(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open record '" + path + "'");
  std::string line;
  if (!std::getline(in, line) || line != record_header()) {
    throw std::runtime_error(path + ":1: not a tribo record of this version (header differs)");
  }
  std::vector<RecordRow> rows;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty()) continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    if (cells.size() != kColumnCount) {
      if (in.eof()) break;  // the last line, cut by a kill: keep everything before it
      throw std::runtime_error(path + ":" + std::to_string(line_no) + ": expected " + std::to_string(kColumnCount) +
                               " columns, got " + std::to_string(cells.size()));
    }
    RecordRow r;
    for (std::size_t i = 0; i < kColumnCount; ++i) {
      try {
        parse(r, kColumns[i], cells[i]);
      } catch (const std::exception&) {
        if (in.eof()) return rows;
        throw std::runtime_error(path + ":" + std::to_string(line_no) + ": column " + kColumns[i].name +
                                 ": malformed value '" + cells[i] + "'");
      }
    }
    rows.push_back(std::move(r));
  }
  return rows;
}

}  // namespace tribo::monitor
