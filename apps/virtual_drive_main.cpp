// tribo-virtual-drive: a CiA 402 servo drive on the UDP transport whose motor is the table model, so that
// tribo-drive-bridge can be tested against something that behaves like a drive. It listens on
// drive.virtual_port and answers whoever sends to it. With run.axes = N it is N drives on one bus (axis a is node
// drive.node_id + a, its table the plant-sim's axis a: plant.* parameters); NMT broadcasts and SYNC reach every
// drive, every other frame the drive of its node.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <atomic>
#include <cmath>
#include <stdexcept>
#include <thread>
#include <vector>

#include "process.hpp"
#include "tribo/common/liveness.hpp"
#include "tribo/common/rt.hpp"
#include "tribo/common/signals.hpp"
#include "tribo/common/time.hpp"
#include "tribo/dds/node.hpp"
#include "tribo/dds/service.hpp"
#include "tribo/drive/transport.hpp"
#include "tribo/drive/virtual_drive.hpp"
#include "tribo/plant/config.hpp"

int main(int argc, char** argv) {
  tribo::apps::Process process("virtual-drive",
      "tribo-virtual-drive: a CiA 402 drive in cyclic synchronous torque mode, its motor the table model");
  CLI::App& app = process.app();
  double duration_s = 0.0;
  app.add_option("--duration", duration_s, "stop after this many seconds (0: until SIGINT/SIGTERM)");
  using namespace tribo;
  return process.run(argc, argv, [&](const Params& params) {
    const auto axes = static_cast<unsigned>(params.run.axes);
    if (params.drive.node_id + params.run.axes - 1 > 127) {
      throw std::invalid_argument("drive.node_id + run.axes - 1 is beyond the last CANopen node id, 127");
    }
    drive::VirtualDriveConfig config;
    config.scaling = drive::DriveScaling{params.drive.counts_per_rev, params.drive.pitch_m, params.drive.gear_ratio,
                                        params.drive.rated_torque_nm};
    config.table = params.plant;  // its table part
    config.period_s = params.rt.period_s;
    config.watchdog_periods = params.drive.watchdog_periods;
    config.max_speed_mps = params.plant.max_speed_mps;
    const RtRequest rt = tribo::apps::plant_realtime(params.rt);
    const RtOutcome outcome = apply_realtime(rt);
    tribo::dds::log_realtime_outcome(outcome, rt);
    auto transport = drive::open_udp(params.drive.virtual_port, "");
    // plant.clock = lockstep (the bridge's, idl/tribo.idl's PlantClock): the drives' time is their SYNCs', one
    // period each, so the table moves a period per SYNC however long the bridge waited for its command; their
    // silence watchdog then counts SYNCs only (the RPDO watchdog, drive.watchdog_periods).
    const bool lockstep = params.plant.clock == plant::ClockMode::lockstep;
    const std::int64_t period_ns = s_to_ns(params.rt.period_s);
    std::int64_t model_ns = now_ns();
    auto clock_ns = [&](bool sync) {  // RT-safe
      if (!lockstep) return now_ns();
      if (sync) model_ns += period_ns;
      return model_ns;
    };
    std::vector<drive::VirtualDrive> drives;  // sized once here
    drives.reserve(axes);
    for (unsigned a = 0; a < axes; ++a) {
      config.node = static_cast<std::uint8_t>(params.drive.node_id + static_cast<int>(a));
      drives.emplace_back(config, plant_profile(params.plant, a), params.plant.initial_position_m, model_ns);
    }
    spdlog::info("{} listening on UDP port {}; {} counts/rev, pitch {} m, gear {}, rated torque {} N m "
                 "({:.4f} N per mille); {} clock", axes == 1 ? fmt::format("node {}", params.drive.node_id)
                                                   : fmt::format("nodes {}-{}", params.drive.node_id,
                                                                 params.drive.node_id + params.run.axes - 1),
                 params.drive.virtual_port, params.drive.counts_per_rev, params.drive.pitch_m,
                 params.drive.gear_ratio, params.drive.rated_torque_nm, config.scaling.newton_per_permille(),
                 lockstep ? "lockstep (a period per SYNC)" : "realtime");

    // Non-RT: logs state changes and watchdog trips; the loop only stores them.
    struct Shown {
      std::atomic<int> state{0};
      std::atomic<std::uint64_t> trips{0};
      std::atomic<std::int64_t> silence_ns{0};
    };
    std::vector<Shown> shown_by_drive(axes);
    std::atomic<bool> done{false};
    std::thread reporter([&] {
      make_thread_normal();
      std::vector<int> shown(axes, -1);
      std::vector<std::uint64_t> shown_trips(axes, 0);
      while (!done.load()) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        for (unsigned a = 0; a < axes; ++a) {
          const std::string who = axes == 1 ? std::string() : fmt::format("node {}: ", params.drive.node_id + a);
          const int s = shown_by_drive[a].state.load();
          if (s != shown[a]) spdlog::info("{}state: {}", who, drive::state_name(static_cast<drive::State>(s)));
          const std::uint64_t trips = shown_by_drive[a].trips.load();
          if (trips != shown_trips[a]) {
            const std::int64_t silent = shown_by_drive[a].silence_ns.load();
            if (silent > 0) {
              spdlog::warn("{}communication lost: no SYNC for {:.2f} ms; abort connection option {} applied", who,
                           silent * 1e-6, params.drive.abort_connection_option);
            } else {
              spdlog::warn("{}communication lost: no RPDO for {} SYNCs; abort connection option {} applied", who,
                           params.drive.watchdog_periods, params.drive.abort_connection_option);
            }
          }
          shown[a] = s;
          shown_trips[a] = trips;
        }
      }
    });

    // Ready once the port is bound (tribo up starts the bridge then; so would a systemd unit ordered after it).
    CycleLiveness loop;
    const tribo::dds::ServiceNotifier service(loop, [] { return true; }, "opening the drives' port",
                                              "answering on UDP port " + std::to_string(params.drive.virtual_port));
    // The drives' loop. RT-safe: no allocation; syscalls: clock reads, ppoll, recvfrom, sendto.
    const std::int64_t end_ns = now_ns() + static_cast<std::int64_t>(duration_s * 1e9);
    drive::CanFrame frame;
    std::uint64_t unrouted = 0;  // frames for a node that is not on this bus
    while (!stop_requested() && (duration_s <= 0.0 || now_ns() < end_ns)) {
      loop.beat();
      drive::Outbox out;
      if (transport->receive(frame, 200)) {
        const unsigned node = frame.id & 0x7F;
        const bool everyone = frame.id == drive::kCobNmt || frame.id == drive::kCobSync;
        const int a = static_cast<int>(node) - params.drive.node_id;
        const std::int64_t at_ns = clock_ns(frame.id == drive::kCobSync && frame.dlc == 0);
        if (everyone) {
          for (auto& d : drives) {
            d.on_frame(frame, at_ns, out);
            for (int i = 0; i < out.count; ++i) transport->send(out.frames[static_cast<std::size_t>(i)]);
            out.count = 0;
          }
        } else if (a >= 0 && a < static_cast<int>(axes)) {
          drives[static_cast<std::size_t>(a)].on_frame(frame, at_ns, out);
        } else {
          ++unrouted;
        }
      } else {
        const std::int64_t at_ns = clock_ns(false);
        for (auto& d : drives) {
          d.on_idle(at_ns, out);
          for (int i = 0; i < out.count; ++i) transport->send(out.frames[static_cast<std::size_t>(i)]);
          out.count = 0;
        }
      }
      for (int i = 0; i < out.count; ++i) transport->send(out.frames[static_cast<std::size_t>(i)]);
      for (unsigned a = 0; a < axes; ++a) {
        shown_by_drive[a].state.store(static_cast<int>(drives[a].state()), std::memory_order_relaxed);
        shown_by_drive[a].silence_ns.store(drives[a].last_trip_silence_ns(), std::memory_order_relaxed);
        shown_by_drive[a].trips.store(drives[a].watchdog_trips(), std::memory_order_relaxed);
      }
    }
    done.store(true);
    reporter.join();
    for (unsigned a = 0; a < axes; ++a) {
      const drive::VirtualDrive& vd = drives[a];
      spdlog::info("stopped{}: {} SYNCs, {} watchdog trips, {} unexpected frames, {} malformed datagrams; x = {:.6f} m",
                   axes == 1 ? std::string() : fmt::format(" node {}", params.drive.node_id + a), vd.syncs(),
                   vd.watchdog_trips(), vd.unexpected_frames() + (a == 0 ? unrouted : 0), transport->malformed(),
                   vd.table().position_m());
    }
    return 0;
  });
}
