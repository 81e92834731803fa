#include "tribo/monitor/record.hpp"

#include <cinttypes>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <type_traits>
#include <variant>

namespace tribo::monitor {
namespace {

using Member = std::variant<double RecordRow::*, std::int64_t RecordRow::*, std::uint64_t RecordRow::*,
                            std::uint32_t RecordRow::*, int RecordRow::*, std::string RecordRow::*>;
struct Column {
  const char* name;
  Member member;
};

#define TRIBO_COLUMN(field) Column{#field, &RecordRow::field}
const Column kColumns[] = {
    TRIBO_COLUMN(time_s),          TRIBO_COLUMN(state_sample_time_ns), TRIBO_COLUMN(axis),
    TRIBO_COLUMN(status_seq),      TRIBO_COLUMN(state_seq),            TRIBO_COLUMN(scheme),
    TRIBO_COLUMN(setpoint_m),      TRIBO_COLUMN(position_m),           TRIBO_COLUMN(velocity_mps),
    TRIBO_COLUMN(error_m),         TRIBO_COLUMN(pd_force_n),           TRIBO_COLUMN(friction_estimate_n),
    TRIBO_COLUMN(command_n),       TRIBO_COLUMN(c_hat),                TRIBO_COLUMN(applied_force_n),
    TRIBO_COLUMN(true_friction_n), TRIBO_COLUMN(saturated),            TRIBO_COLUMN(input_valid),
    TRIBO_COLUMN(wake_latency_us), TRIBO_COLUMN(sample_age_us),        TRIBO_COLUMN(compute_us),
    TRIBO_COLUMN(plant_command_latency_us), TRIBO_COLUMN(plant_wake_latency_us), TRIBO_COLUMN(states_skipped),
    TRIBO_COLUMN(status_dropped),  TRIBO_COLUMN(deadline_misses),      TRIBO_COLUMN(cycle_allocations),
    TRIBO_COLUMN(plant_commands_missed), TRIBO_COLUMN(plant_fault_flags), TRIBO_COLUMN(cpu_time_ms),
    TRIBO_COLUMN(rss_kib),         TRIBO_COLUMN(minor_faults),         TRIBO_COLUMN(plant_cpu_time_ms),
    TRIBO_COLUMN(plant_rss_kib),   TRIBO_COLUMN(plant_minor_faults),   TRIBO_COLUMN(controller_state),
    TRIBO_COLUMN(controller_faults), TRIBO_COLUMN(in_control),         TRIBO_COLUMN(config_revision),
    TRIBO_COLUMN(blending),        TRIBO_COLUMN(controller_id),
};
#undef TRIBO_COLUMN
constexpr std::size_t kColumnCount = sizeof(kColumns) / sizeof(kColumns[0]);

void format(const RecordRow& r, const Member& m, std::string& out) {
  char buf[64];
  std::visit(
      [&](auto member) {
        using T = std::decay_t<decltype(r.*member)>;
        if constexpr (std::is_same_v<T, double>) {
          std::snprintf(buf, sizeof buf, "%.12g", r.*member);
        } else if constexpr (std::is_same_v<T, std::string>) {
          out += r.*member;
          return;
        } else if constexpr (std::is_signed_v<T>) {
          std::snprintf(buf, sizeof buf, "%" PRId64, static_cast<std::int64_t>(r.*member));
        } else {
          std::snprintf(buf, sizeof buf, "%" PRIu64, static_cast<std::uint64_t>(r.*member));
        }
        out += buf;
      },
      m);
}

void parse(RecordRow& r, const Member& m, const std::string& cell) {
  std::visit(
      [&](auto member) {
        using T = std::decay_t<decltype(r.*member)>;
        std::size_t used = 0;
        if constexpr (std::is_same_v<T, double>) {
          r.*member = std::stod(cell, &used);
        } else if constexpr (std::is_same_v<T, std::string>) {
          r.*member = cell;
          used = cell.size();
        } else if constexpr (std::is_signed_v<T>) {
          r.*member = static_cast<T>(std::stoll(cell, &used));
        } else {
          r.*member = static_cast<T>(std::stoull(cell, &used));
        }
        if (used != cell.size()) throw std::invalid_argument(cell);
      },
      m);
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
  std::string line;
  line.reserve(512);
  for (std::size_t i = 0; i < kColumnCount; ++i) {
    if (i) line += ',';
    format(r, kColumns[i].member, line);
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
        parse(r, kColumns[i].member, cells[i]);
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
