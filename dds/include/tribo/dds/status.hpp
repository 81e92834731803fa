#pragma once
// The status rows (common/status_row.hpp) <-> the IDL's ControllerTick and AxisStatus, field by field from the
// one list. RT-safe (no allocation): the controller's helper thread fills, the monitor and the tools read.
#include "tribo.h"
#include "tribo/common/status_row.hpp"

namespace tribo::dds {

msg::ControllerState to_msg(ControllerState state) noexcept;
ControllerState from_msg(msg::ControllerState state) noexcept;

// axis_count, which frames the batch, is the caller's.
void fill(msg::ControllerTick& out, const TickRow& tick) noexcept;
void fill(msg::AxisStatus& out, const AxisRow& row) noexcept;
TickRow from_msg(const msg::ControllerTick& tick) noexcept;
AxisRow from_msg(const msg::AxisStatus& row) noexcept;

}  // namespace tribo::dds
