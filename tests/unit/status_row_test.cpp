// The status row's one list (common/status_row.hpp) against the IDL it mirrors, and the DDS fill and read it
// drives (dds/status.hpp).
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "tribo/dds/status.hpp"

namespace {

// The member names of `struct name { ... };` in idl/tribo.idl, in order.
std::vector<std::string> idl_members(const std::string& name) {
  std::ifstream in(std::string(TRIBO_SOURCE_DIR) + "/idl/tribo.idl");
  std::stringstream all;
  all << in.rdbuf();
  const std::string text = all.str();
  const std::size_t at = text.find("struct " + name + " {");
  EXPECT_NE(at, std::string::npos) << name << " not in idl/tribo.idl";
  const std::size_t end = text.find("};", at);
  std::istringstream body(text.substr(at, end - at));
  std::vector<std::string> out;
  const std::regex member(R"(^\s*(?:@key\s+)?[\w:<>, ]+?\s+(\w+)\s*(?:\[[^\]]*\])?;)");
  std::string line;
  std::getline(body, line);  // the struct's own line
  while (std::getline(body, line)) {
    std::smatch m;
    if (std::regex_search(line, m, member)) out.push_back(m[1]);
  }
  return out;
}

#define TRIBO_NAME(type, field, column, unit, init) #field,
const std::vector<std::string> kTick = {TRIBO_TICK_FIELDS(TRIBO_NAME)};
const std::vector<std::string> kAxis = {TRIBO_AXIS_FIELDS(TRIBO_NAME)};
#undef TRIBO_NAME

// A value unlike the field's default (and unlike every other field's).
template <typename T>
void nudge(T& v, std::uint64_t& n) {
  if constexpr (std::is_same_v<T, bool>) {
    v = !v;
  } else if constexpr (std::is_enum_v<T>) {
    v = static_cast<T>((static_cast<std::size_t>(v) + 1) % choice_names(T{}).size());
  } else {
    v = static_cast<T>(1000 + n++);
  }
}

}  // namespace

TEST(StatusRow, TheListsAreTheIdlsFieldsInItsOrder) {
  std::vector<std::string> tick = kTick;
  tick.push_back("axis_count");  // frames the batch: the caller's
  EXPECT_EQ(idl_members("ControllerTick"), tick);
  EXPECT_EQ(idl_members("AxisStatus"), kAxis);
}

TEST(StatusRow, EveryFieldGoesOverTheWireAndBack) {
  // Every field set away from its default, so that one the fill or the read leaves out shows as a difference.
  tribo::TickRow tick;
  tribo::AxisRow axis;
  std::uint64_t n = 1;
#define TRIBO_SET(type, field, column, unit, init) nudge(row.field, n);
  {
    auto& row = tick;
    TRIBO_TICK_FIELDS(TRIBO_SET)
  }
  {
    auto& row = axis;
    TRIBO_AXIS_FIELDS(TRIBO_SET)
  }
#undef TRIBO_SET
  tribo::msg::ControllerTick tick_msg;
  tribo::msg::AxisStatus axis_msg;
  tribo::dds::fill(tick_msg, tick);
  tribo::dds::fill(axis_msg, axis);
  const tribo::TickRow tick_back = tribo::dds::from_msg(tick_msg);
  const tribo::AxisRow axis_back = tribo::dds::from_msg(axis_msg);
#define TRIBO_SAME(type, field, column, unit, init) EXPECT_TRUE(row.field == back.field) << #field;
  {
    const auto& row = tick;
    const auto& back = tick_back;
    TRIBO_TICK_FIELDS(TRIBO_SAME)
  }
  {
    const auto& row = axis;
    const auto& back = axis_back;
    TRIBO_AXIS_FIELDS(TRIBO_SAME)
  }
#undef TRIBO_SAME
  EXPECT_EQ(axis_msg.error_m(), axis.error_m);
  EXPECT_EQ(tick_msg.controller_id(), tick.controller_id);
}
