// tribo-virtual-drive: a CiA 402 servo drive on the UDP transport whose motor is the table model, so that
// tribo-drive-bridge can be tested against something that behaves like a drive. It listens on
// drive.virtual_port and answers whoever sends to it; its table is the plant-sim's (plant.* parameters, axis 0).
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <atomic>
#include <thread>

#include "tribo/common/params.hpp"
#include "tribo/common/rt.hpp"
#include "tribo/common/signals.hpp"
#include "tribo/dds/node.hpp"
#include "tribo/drive/transport.hpp"
#include "tribo/drive/virtual_drive.hpp"
#include "tribo/plant/config.hpp"

int main(int argc, char** argv) {
  CLI::App app{"tribo-virtual-drive: a CiA 402 drive in cyclic synchronous torque mode, its motor the table model"};
  tribo::dds::CommonOptions common;
  tribo::dds::add_common_options(app, common);
  double duration_s = 0.0;
  app.add_option("--duration", duration_s, "stop after this many seconds (0: until SIGINT/SIGTERM)");
  CLI11_PARSE(app, argc, argv);
  tribo::dds::setup_logging("virtual-drive");
  using namespace tribo;
  try {
    const Params params = tribo::dds::load_params(common);
    drive::VirtualDriveConfig config;
    config.node = static_cast<std::uint8_t>(params.drive.node_id);
    config.scaling = drive::DriveScaling{params.drive.counts_per_rev, params.drive.pitch_m, params.drive.gear_ratio,
                                        params.drive.rated_torque_nm};
    config.table = plant::table_params_from(params);
    config.period_s = params.rt.period_s;
    config.watchdog_periods = params.drive.watchdog_periods;
    config.max_speed_mps = params.plant.max_speed_mps;
    const RtRequest rt{params.rt.plant_priority, params.rt.plant_cpu, true, false, params.rt.memory_lock == "all"};
    const RtOutcome outcome = apply_realtime(rt);
    tribo::dds::log_realtime_outcome(outcome, rt);
    install_stop_handlers();
    auto transport = drive::open_udp(params.drive.virtual_port, "");
    drive::VirtualDrive vd(config, plant_profile(params.plant, 0), params.plant.initial_position_m, now_ns());
    spdlog::info("node {} listening on UDP port {}; {} counts/rev, pitch {} m, gear {}, rated torque {} N m "
                 "({:.4f} N per mille)", params.drive.node_id, params.drive.virtual_port, params.drive.counts_per_rev,
                 params.drive.pitch_m, params.drive.gear_ratio, params.drive.rated_torque_nm,
                 config.scaling.newton_per_permille());

    // Non-RT: logs state changes and watchdog trips; the loop only stores them.
    std::atomic<int> state{static_cast<int>(vd.state())};
    std::atomic<std::uint64_t> trips{0};
    std::atomic<std::int64_t> silence_ns{0};
    std::atomic<bool> done{false};
    std::thread reporter([&] {
      make_thread_normal();
      int shown = -1;
      std::uint64_t shown_trips = 0;
      while (!done.load()) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        const int s = state.load();
        if (s != shown) spdlog::info("state: {}", drive::state_name(static_cast<drive::State>(s)));
        if (trips.load() != shown_trips) {
          const std::int64_t silent = silence_ns.load();
          if (silent > 0) {
            spdlog::warn("communication lost: no SYNC for {:.2f} ms; abort connection option {} applied", silent * 1e-6,
                         params.drive.abort_connection_option);
          } else {
            spdlog::warn("communication lost: no RPDO for {} SYNCs; abort connection option {} applied",
                         params.drive.watchdog_periods, params.drive.abort_connection_option);
          }
        }
        shown = s;
        shown_trips = trips.load();
      }
    });

    // The drive's loop. RT-safe: no allocation; syscalls: clock reads, ppoll, recvfrom, sendto.
    const std::int64_t end_ns = now_ns() + static_cast<std::int64_t>(duration_s * 1e9);
    drive::CanFrame frame;
    while (!stop_requested() && (duration_s <= 0.0 || now_ns() < end_ns)) {
      drive::Outbox out;
      if (transport->receive(frame, 200)) {
        vd.on_frame(frame, now_ns(), out);
      } else {
        vd.on_idle(now_ns(), out);
      }
      for (int i = 0; i < out.count; ++i) transport->send(out.frames[static_cast<std::size_t>(i)]);
      state.store(static_cast<int>(vd.state()), std::memory_order_relaxed);
      silence_ns.store(vd.last_trip_silence_ns(), std::memory_order_relaxed);
      trips.store(vd.watchdog_trips(), std::memory_order_relaxed);
    }
    done.store(true);
    reporter.join();
    spdlog::info("stopped: {} SYNCs, {} watchdog trips, {} unexpected frames, {} malformed datagrams; x = {:.6f} m",
                 vd.syncs(), vd.watchdog_trips(), vd.unexpected_frames(), transport->malformed(),
                 vd.table().position_m());
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 0;
}
