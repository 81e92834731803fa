// The offline twin runs the controller's session (sim/offline.hpp): its start, the envelope, a plant's gap and an
// operator's enable happen offline as they do live, sample for sample.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "tribo/sim/offline.hpp"

using namespace tribo;
using sim::OfflineEvent;

namespace {

std::vector<monitor::RecordRow> run(const Params& p, std::vector<OfflineEvent> events = {}) {
  sim::OfflineLoop loop(p, plant_profile(p.plant), controller_profile(p), 0.0, std::move(events));
  std::vector<monitor::RecordRow> rows;
  loop.run([&rows](const monitor::RecordRow& r, const control::AxisController&) { rows.push_back(r); });
  return rows;
}

Params paper(double seconds) {
  Params p;
  p.run.duration_s = seconds;
  return p;
}

}  // namespace

TEST(OfflineSession, TheTwinStartsAfterTheConsistentSamplesAndRunsItsDurationDriven) {
  const Params p = paper(1.0);
  const auto rows = run(p);
  const std::size_t k0 = static_cast<std::size_t>(p.controller.supervisor.consistent_samples - 1);
  ASSERT_EQ(rows.size(), 1000u + k0);
  for (std::size_t i = 0; i < k0; ++i) {
    EXPECT_EQ(rows[i].state, ControllerState::waiting) << "row " << i;
    EXPECT_EQ(rows[i].consistent_samples, i + 1) << "row " << i;
    EXPECT_EQ(rows[i].command_n, 0.0) << "row " << i;
  }
  for (std::size_t i = k0; i < rows.size(); ++i) {
    ASSERT_EQ(rows[i].state, ControllerState::active) << "row " << i;
    ASSERT_TRUE(rows[i].in_control) << "row " << i;
    ASSERT_EQ(rows[i].seq, i + 1) << "row " << i;
  }
  EXPECT_NE(rows[k0].command_n, 0.0) << "the first plant taken on its own gets the law at once (the paper's start)";
  EXPECT_EQ(rows[k0].controller_id, sim::kTwinControllerId);
}

TEST(OfflineSession, TheEnvelopeStopsTheAxisOfflineAsLive) {
  Params p = paper(2.0);
  p.controller.envelope.travel_max_m = 0.5;  // the reference's first stroke goes to 1.1 m
  const auto rows = run(p);
  std::size_t trip = 0;
  while (trip < rows.size() && rows[trip].state != ControllerState::latched) ++trip;
  ASSERT_LT(trip, rows.size()) << "the axis passed the soft travel limit and was not stopped";
  EXPECT_GT(rows[trip].position_m, 0.5);
  EXPECT_LT(rows[trip - 1].position_m, 0.5 + 1e-2) << "stopped at the sample it left the envelope";
  EXPECT_EQ(rows[trip].faults & kFaultTravel, kFaultTravel);
  for (std::size_t i = trip; i < rows.size(); ++i) {
    ASSERT_EQ(rows[i].state, ControllerState::latched) << "row " << i << ": latched until an enable";
    ASSERT_EQ(rows[i].command_n, 0.0) << "row " << i;
  }
}

TEST(OfflineSession, AGapOfTheVirtualPlantLatchesAndAnEnableDrivesAgainBumplessly) {
  Params p = paper(3.0);
  const std::uint64_t gap_tick = 1000, enable_tick = 1500;
  const auto rows = run(p, {{gap_tick, OfflineEvent::Kind::plant_gap, 10}, {enable_tick, OfflineEvent::Kind::enable, 0}});
  const std::size_t g = gap_tick - 1, e = enable_tick - 1;  // rows are 0-based, ticks 1-based
  ASSERT_GT(rows.size(), e + 10);
  EXPECT_EQ(rows[g - 1].state, ControllerState::active);
  EXPECT_EQ(rows[g].state_seq, rows[g - 1].state_seq + 11) << "ten samples lost";
  EXPECT_EQ(rows[g].state, ControllerState::latched);
  EXPECT_NE(rows[g].faults & (kFaultPlantLost | kFaultPlantGap), 0u);
  for (std::size_t i = g; i < e; ++i) {
    ASSERT_EQ(rows[i].state, ControllerState::latched) << "row " << i;
    ASSERT_EQ(rows[i].command_n, 0.0) << "row " << i;
  }
  EXPECT_EQ(rows[e].state, ControllerState::active) << "the enable drives the plant at its next consistent sample";
  EXPECT_EQ(rows[e].faults, 0u) << "an enable clears the faults";
  // Bumpless: the same plant, so the command slews from the last one it was driven with (axis_session.hpp).
  EXPECT_LE(std::fabs(rows[e].command_n - rows[g - 1].command_n), p.controller.axis.output.bumpless_step_n + 1e-9);
  EXPECT_EQ(rows.back().state, ControllerState::active);
}

TEST(OfflineSession, WithPlantLossResumeTheSamePlantIsDrivenAgainWithoutAnEnable) {
  Params p = paper(2.0);
  p.controller.supervisor.plant_loss = control::PlantLoss::resume;
  const auto rows = run(p, {{1000, OfflineEvent::Kind::plant_gap, 10}});
  std::size_t resumed = 999;
  while (resumed < rows.size() && rows[resumed].state != ControllerState::active) ++resumed;
  ASSERT_LT(resumed, rows.size()) << "never driven again";
  EXPECT_LE(resumed, 999u + 1u) << "the same plant's next sample in sequence resumes";
  EXPECT_EQ(rows.back().state, ControllerState::active);
}

// The twin's ballbar: where the table itself was at each sample. On a rigid table with an exact sensor it is the
// record's position; on two masses read at the motor the table trails the motor by the screw's wind-up, the force
// it carries over the stiffness (at constant speed: the friction), which the encoder's record does not show.
TEST(OfflineSession, TheBallbarReadsTheTableBehindTheScrewNotTheMotorsEncoder) {
  Params p;
  load_params_yaml(std::string(TRIBO_SOURCE_DIR) + "/config/ballscrew.yaml", p);
  for (const char* s : {"plant.position_noise_m=0", "plant.encoder_resolution_m=0", "reference.shape=sine",
                        "run.duration_s=2", "controller.kp_n_per_m=135141", "controller.kd_n_s_per_m=1836.66"}) {
    set_param(s, p);
  }
  auto gap = [](const Params& q, double& friction_n) {
    sim::OfflineLoop loop(q, plant_profile(q.plant), controller_profile(q), 0.0);
    double worst_m = 0.0;
    loop.run([&](const monitor::RecordRow& r, const control::AxisController&) {
      // Mid-stroke of the first half period (2 s sine: the speed peaks at 1 s), the table sliding.
      if (r.time_s < 0.9 || r.time_s > 1.1) return;
      const double d = r.position_m - loop.table_position_m(r.axis);
      if (std::fabs(d) > std::fabs(worst_m)) {
        worst_m = d;
        friction_n = r.true_friction_n;
      }
    });
    return worst_m;
  };
  double friction_n = 0.0;
  validate(p);
  EXPECT_EQ(gap(p, friction_n), 0.0) << "rigid: the encoder reads the table";
  load_params_yaml(std::string(TRIBO_SOURCE_DIR) + "/config/ballscrew-two-mass.yaml", p);
  validate(p);
  const double wind_up_m = gap(p, friction_n);
  // The screw carries the friction and the table's inertia (12 kg at under 0.3 m/s^2 here: under 4 N).
  EXPECT_NEAR(wind_up_m, friction_n / p.plant.screw_stiffness_n_per_m, 4.0 / p.plant.screw_stiffness_n_per_m)
      << "the motor leads by the wind-up";
  EXPECT_GT(std::fabs(wind_up_m), 5e-6) << "a ballbar on the table sees what the encoder does not";
}
