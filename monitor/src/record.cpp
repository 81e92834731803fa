#include "tribo/monitor/record.hpp"

#include <cinttypes>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace tribo::monitor {

const char* const kRecordHeader =
    "time_s,state_sample_time_ns,status_seq,state_seq,scheme,setpoint_m,position_m,velocity_mps,error_m,"
    "pd_force_n,friction_estimate_n,command_n,c_hat,applied_force_n,true_friction_n,saturated,input_valid,"
    "sample_age_us,compute_us,plant_command_latency_us,states_skipped,status_dropped,cycle_allocations,plant_commands_missed,"
    "plant_fault_flags";

RecordWriter::RecordWriter(const std::string& path) : file_(std::fopen(path.c_str(), "w")) {
  if (file_ == nullptr) throw std::runtime_error("cannot create record file '" + path + "'");
  std::fprintf(file_, "%s\n", kRecordHeader);
}

RecordWriter::~RecordWriter() {
  if (file_ != nullptr) std::fclose(file_);
}

void RecordWriter::write(const RecordRow& r) {
  std::fprintf(file_,
               "%.6f,%" PRId64 ",%" PRIu64 ",%" PRIu64 ",%s,%.9g,%.12g,%.12g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%d,%d,"
               "%.3f,%.3f,%.3f,%" PRIu64 ",%" PRIu64 ",%" PRIu64 ",%" PRIu64 ",%u\n",
               r.time_s, r.state_sample_time_ns, r.status_seq, r.state_seq, r.scheme.c_str(), r.setpoint_m,
               r.position_m, r.velocity_mps, r.error_m, r.pd_force_n, r.friction_estimate_n, r.command_n, r.c_hat,
               r.applied_force_n, r.true_friction_n, r.saturated, r.input_valid, r.sample_age_us, r.compute_us,
               r.plant_command_latency_us, r.states_skipped, r.status_dropped, r.cycle_allocations, r.plant_commands_missed,
               r.plant_fault_flags);
  ++rows_;
}

void RecordWriter::flush() { std::fflush(file_); }

namespace {
constexpr std::size_t kColumns = 25;
}

std::vector<RecordRow> read_record(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open record '" + path + "'");
  std::string line;
  if (!std::getline(in, line) || line != kRecordHeader) {
    throw std::runtime_error(path + ":1: not a tribo record (header differs)");
  }
  std::vector<RecordRow> rows;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty()) continue;
    std::vector<std::string> c;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) c.push_back(cell);
    if (c.size() != kColumns) {
      // A record cut by a kill -9 ends in a partial line: keep everything before it.
      if (in.eof()) break;
      throw std::runtime_error(path + ":" + std::to_string(line_no) + ": expected " + std::to_string(kColumns) + " columns, got " +
                               std::to_string(c.size()));
    }
    try {
      RecordRow r;
      std::size_t i = 0;
      r.time_s = std::stod(c[i++]);
      r.state_sample_time_ns = std::stoll(c[i++]);
      r.status_seq = std::stoull(c[i++]);
      r.state_seq = std::stoull(c[i++]);
      r.scheme = c[i++];
      r.setpoint_m = std::stod(c[i++]);
      r.position_m = std::stod(c[i++]);
      r.velocity_mps = std::stod(c[i++]);
      r.error_m = std::stod(c[i++]);
      r.pd_force_n = std::stod(c[i++]);
      r.friction_estimate_n = std::stod(c[i++]);
      r.command_n = std::stod(c[i++]);
      r.c_hat = std::stod(c[i++]);
      r.applied_force_n = std::stod(c[i++]);
      r.true_friction_n = std::stod(c[i++]);
      r.saturated = std::stoi(c[i++]);
      r.input_valid = std::stoi(c[i++]);
      r.sample_age_us = std::stod(c[i++]);
      r.compute_us = std::stod(c[i++]);
      r.plant_command_latency_us = std::stod(c[i++]);
      r.states_skipped = std::stoull(c[i++]);
      r.status_dropped = std::stoull(c[i++]);
      r.cycle_allocations = std::stoull(c[i++]);
      r.plant_commands_missed = std::stoull(c[i++]);
      r.plant_fault_flags = static_cast<std::uint32_t>(std::stoul(c[i++]));
      rows.push_back(std::move(r));
    } catch (const std::exception&) {
      throw std::runtime_error(path + ":" + std::to_string(line_no) + ": malformed value in '" + line + "'");
    }
  }
  return rows;
}

}  // namespace tribo::monitor
