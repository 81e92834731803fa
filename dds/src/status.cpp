#include "tribo/dds/status.hpp"

#include "tribo/dds/node.hpp"

namespace tribo::dds {
namespace {

// The wire's form of a row's value and back: the enums have their IDL twins, the rest is the same.
template <typename T>
T wire(T v) noexcept {
  return v;
}
msg::Scheme wire(Scheme v) noexcept { return to_msg(v); }
msg::ControllerState wire(ControllerState v) noexcept { return to_msg(v); }

template <typename T, typename W>
T unwire(W v) noexcept {
  if constexpr (std::is_enum_v<T>) {
    return from_msg(v);
  } else {
    return static_cast<T>(v);
  }
}

}  // namespace

msg::ControllerState to_msg(ControllerState s) noexcept {
  switch (s) {
    case ControllerState::waiting: return msg::CONTROLLER_WAITING;
    case ControllerState::active: return msg::CONTROLLER_ACTIVE;
    case ControllerState::latched: return msg::CONTROLLER_LATCHED;
    case ControllerState::standby: return msg::CONTROLLER_STANDBY;
  }
  return msg::CONTROLLER_WAITING;
}

ControllerState from_msg(msg::ControllerState s) noexcept {
  switch (s) {
    case msg::CONTROLLER_WAITING: return ControllerState::waiting;
    case msg::CONTROLLER_ACTIVE: return ControllerState::active;
    case msg::CONTROLLER_LATCHED: return ControllerState::latched;
    case msg::CONTROLLER_STANDBY: return ControllerState::standby;
  }
  return ControllerState::waiting;
}

#define TRIBO_FILL(type, field, column, unit, init) out.field(wire(in.field));
#define TRIBO_READ(type, field, column, unit, init) out.field = unwire<type>(in.field());

void fill(msg::ControllerTick& out, const TickRow& in) noexcept { TRIBO_TICK_FIELDS(TRIBO_FILL) }
void fill(msg::AxisStatus& out, const AxisRow& in) noexcept { TRIBO_AXIS_FIELDS(TRIBO_FILL) }

TickRow from_msg(const msg::ControllerTick& in) noexcept {
  TickRow out;
  TRIBO_TICK_FIELDS(TRIBO_READ)
  return out;
}

AxisRow from_msg(const msg::AxisStatus& in) noexcept {
  AxisRow out;
  TRIBO_AXIS_FIELDS(TRIBO_READ)
  return out;
}

#undef TRIBO_FILL
#undef TRIBO_READ

}  // namespace tribo::dds
