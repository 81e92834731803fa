#pragma once
// The machine of a serialized sample, read where every topic of a machine carries it: first, as its key
// (idl/tribo.idl: `@key unsigned long machine` leads MachineState, MachineCommand, ControllerStatusBatch,
// FrictionProfile and ControllerConfig). The readers of one machine filter on it (dds/src/machine_filter.hpp).
#include <cstdint>

namespace tribo::dds {

// The machine a serialized sample names (its first member, after the encapsulation and, for a delimited XCDR2
// encoding, its DHEADER), or -1 if its encoding does not put it there (a parameter list: the listener decides).
// RT-safe.
std::int64_t serialized_machine(const unsigned char* data, std::uint32_t length) noexcept;

}  // namespace tribo::dds
