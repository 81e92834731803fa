// Identifying the axis (calibrate/identify.hpp): a multisine added to the command of a PD holding a constant-speed
// run on the simulated axis (the plant's table model, with friction, the command taking effect a delay after each
// sample), the frequency response measured from it, and the model fitted: the two-mass ballscrew's mass, mode and
// delay, and a rigid table's mass, against the values the simulation was given.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "tribo/calibrate/identify.hpp"
#include "tribo/calibrate/run.hpp"
#include "tribo/params/params.hpp"
#include "tribo/plant/config.hpp"
#include "tribo/plant/table_model.hpp"
#include "tribo/plant/virtual_plant.hpp"

using namespace tribo;
using tribo::calibrate::AxisModel;

namespace {
constexpr double kPeriod = 1e-3;

plant::TableParams two_mass(double hz, double motor_kg, double table_kg) {
  plant::TableParams p;
  p.mass_kg = table_kg;
  p.motor_mass_kg = motor_kg;
  const double w = 2.0 * M_PI * hz;
  p.screw_stiffness_n_per_m = w * w / (1.0 / motor_kg + 1.0 / table_kg);
  const double mu = motor_kg * table_kg / (motor_kg + table_kg);
  p.screw_damping_n_s_per_m = 2.0 * 0.03 * std::sqrt(p.screw_stiffness_n_per_m * mu);
  p.viscous_n_s_per_m = 100.0;
  p.travel_min_m = -1.0;
  p.travel_max_m = 1.0;
  return p;
}

// The run: 7 periods of 1 s of the multisine on a PD holding 50 mm/s; returns the commands and the encoder.
void run(const plant::TableParams& p, double delay_s, double resolution_m, const calibrate::Multisine& e,
         std::vector<double>& u, std::vector<double>& y) {
  plant::TableModel t(p, ProfileSet::symmetric(FrictionProfile(1.0, 0.0, {50.0})), 0.0);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0.0, resolution_m > 0.0 ? 0.2 * resolution_m : 0.0);
  double previous = 0.0, last_x = 0.0;
  for (long k = 0; k < 7 * e.period_samples(); ++k) {
    double x = t.position_m();
    if (resolution_m > 0.0) x = resolution_m * std::round((x + noise(rng)) / resolution_m);
    const double v = k == 0 ? 0.0 : (x - last_x) / kPeriod;
    last_x = x;
    const double x_ref = 0.05 * k * kPeriod;
    const double command = -12500.0 * (x - x_ref) - 800.0 * (v - 0.05) + e.at(k);
    u.push_back(command);
    y.push_back(x);
    if (delay_s > 0.0) t.advance(delay_s, previous);
    t.advance(kPeriod - delay_s, command);
    previous = command;
  }
}

AxisModel given(bool at_table, double resolution_m) {
  AxisModel a;
  a.period_s = kPeriod;
  a.encoder_at_table = at_table;
  a.encoder_resolution_m = resolution_m;
  return a;
}
}  // namespace

TEST(Identify, TheTwoMassBallscrewsMassModeAndDelayFromAMultisineInClosedLoop) {
  const calibrate::Multisine e(1000, kPeriod, 2.0, 450.0, 80, 40.0);
  for (const double resolution : {0.0, 0.5e-6}) {
    SCOPED_TRACE(resolution > 0.0 ? "a 0.5 um encoder, with noise" : "exact positions");
    std::vector<double> u, y;
    run(two_mass(150.0, 8.0, 12.0), 0.3e-3, resolution, e, u, y);
    const auto response = calibrate::measure_response(e, u, y, 1);
    const calibrate::AxisFit fit = calibrate::fit_axis(response, given(false, resolution), true);
    std::printf("mass %.3f +- %.3f kg (%.2f + %.2f), mode %.2f +- %.2f Hz, zeta %.4f, delay %.1f +- %.1f us, b %.1f; "
                "residual %.2f dB, %.2f deg; %d iterations\n", fit.model.moving_mass_kg(), fit.moving_mass_se_kg,
                fit.model.motor_mass_kg, fit.model.table_mass_kg, fit.resonance_hz, fit.resonance_se_hz,
                fit.damping_ratio, 1e6 * fit.model.delay_s, 1e6 * fit.delay_se_s, fit.model.viscous_n_s_per_m,
                fit.rms_db, fit.rms_deg, fit.iterations);
    EXPECT_NEAR(fit.model.moving_mass_kg(), 20.0, 0.05 * 20.0);
    EXPECT_NEAR(fit.resonance_hz, 150.0, 0.05 * 150.0);
    EXPECT_NEAR(fit.model.delay_s, 0.3e-3, 0.1e-3);
  }
}

TEST(Identify, TablesOfOtherStiffnessAndMassAndARigidOne) {
  const calibrate::Multisine e(1000, kPeriod, 2.0, 450.0, 80, 60.0);
  for (const auto& [hz, m1, m2] : {std::tuple{80.0, 10.0, 30.0}, std::tuple{220.0, 4.0, 6.0}}) {
    SCOPED_TRACE(std::to_string(hz) + " Hz");
    std::vector<double> u, y;
    run(two_mass(hz, m1, m2), 0.1e-3, 0.0, e, u, y);
    const auto response = calibrate::measure_response(e, u, y, 1);
    const calibrate::AxisFit fit = calibrate::fit_axis(response, given(false, 0.0), true);
    EXPECT_NEAR(fit.model.moving_mass_kg(), m1 + m2, 0.05 * (m1 + m2));
    EXPECT_NEAR(fit.resonance_hz, hz, 0.05 * hz);
    EXPECT_NEAR(fit.model.delay_s, 0.1e-3, 0.1e-3);
    // An error estimate is one (the viscous term, none here, sits at its bound: it must not zero the others).
    EXPECT_GT(fit.moving_mass_se_kg, 0.0);
    EXPECT_LT(fit.moving_mass_se_kg, 0.05 * (m1 + m2));
    EXPECT_GT(fit.resonance_se_hz, 0.0);
  }
  plant::TableParams rigid;
  rigid.mass_kg = 20.0;
  rigid.viscous_n_s_per_m = 100.0;
  rigid.travel_min_m = -1.0;
  rigid.travel_max_m = 1.0;
  std::vector<double> u, y;
  run(rigid, 0.5e-3, 0.0, e, u, y);
  const calibrate::AxisFit fit = calibrate::fit_axis(calibrate::measure_response(e, u, y, 1), given(false, 0.0), false);
  EXPECT_NEAR(fit.model.moving_mass_kg(), 20.0, 0.05 * 20.0);
  EXPECT_NEAR(fit.model.delay_s, 0.5e-3, 0.1e-3);
}

namespace {
// The virtual plant, stalled as a busy host stalls a live one: before every `every`-th read of the windows given, the
// table runs on for 3 periods whose samples never reach the identification (its command held that long).
class StallingPlant final : public PlantInterface {
 public:
  StallingPlant(plant::VirtualPlant& plant, std::vector<std::pair<long, long>> windows, long every)
      : plant_(plant), windows_(std::move(windows)), every_(every) {}
  bool read(PlantReading& s, double timeout_s) override {
    for (const auto& [from, to] : windows_) {
      if (reads_ >= from && reads_ < to && (reads_ - from) % every_ == 0) plant_.skip(3);
    }
    ++reads_;
    return plant_.read(s, timeout_s);
  }
  void write(double force_n, bool enable) override { plant_.write(force_n, enable); }
  const char* why_not() const noexcept override { return ""; }
  std::optional<std::pair<ProfileSet, double>> truth() override { return plant_.truth(); }
  void publish_measured(const ProfileSet& p) override { plant_.publish_measured(p); }

 private:
  plant::VirtualPlant& plant_;
  std::vector<std::pair<long, long>> windows_;
  long every_, reads_ = 0;
};
}  // namespace

// `tribo calibrate identify`'s run on the two-mass ballscrew through the plant interface, the plant stalled every
// 50 ms through two of its seven periods: those two are found (the sample clock's jumps) and left out of the
// averaging, and the fit is within 5 % of the axis; averaged in, they move it further.
TEST(Identify, PeriodsInWhichThePlantStalledAreLeftOut) {
  Params p;
  load_params_yaml(std::string(TRIBO_SOURCE_DIR) + "/config/ballscrew.yaml", p);
  load_params_yaml(std::string(TRIBO_SOURCE_DIR) + "/config/ballscrew-two-mass.yaml", p);
  const calibrate::Multisine e(1000, kPeriod, 10.0, 450.0, 80, 0.1 * p.controller.axis.output.force_limit_n);
  calibrate::IdentifyConfig c;
  c.speed_mps = 0.02;
  c.kp_n_per_m = p.controller.axis.gains.kp_n_per_m;
  c.kd_n_s_per_m = p.controller.axis.gains.kd_n_s_per_m;
  c.force_limit_n = p.controller.axis.output.force_limit_n;
  c.travel_min_m = p.plant.travel_min_m;
  c.travel_max_m = p.plant.travel_max_m;
  struct Result {
    calibrate::AxisFit fit;
    std::vector<int> disturbance;
  };
  auto identify = [&](bool stalls, bool leave_out) {
    plant::VirtualPlant emu(plant::emulator_config_from(p.plant, p.rt.period_s), plant_profile(p.plant),
                            p.plant.initial_position_m, 100e-6);
    calibrate::IdentifyRun run(c, e, kPeriod, p.plant.initial_position_m);
    // Read 0 samples the start; the acceleration to 20 mm/s at 0.5 m/s^2 takes 40 reads, then the excitation's
    // periods of 1000 (a stall costs the identification no read: the periods stay where they are).
    std::vector<std::pair<long, long>> windows;
    if (stalls) windows = {{41 + 2 * 1000 + 25, 41 + 3 * 1000}, {41 + 4 * 1000 + 25, 41 + 5 * 1000}};
    StallingPlant plant(emu, windows, 50);
    calibrate::run_scan(run, plant);
    EXPECT_FALSE(run.failed()) << run.failure();
    const std::vector<char> all;
    const std::vector<char> kept = leave_out ? calibrate::averaged_periods(run.disturbance(), 1) : all;
    const auto response = calibrate::measure_response(e, run.commands(), run.positions(), 1, kept);
    return Result{calibrate::fit_axis(response, given(false, p.plant.encoder_resolution_m), true), run.disturbance()};
  };
  const Result calm = identify(false, true), left_out = identify(true, true), averaged = identify(true, false);
  auto off = [](const Result& r) {
    return std::max(std::fabs(r.fit.model.moving_mass_kg() / 20.0 - 1.0), std::fabs(r.fit.resonance_hz / 150.0 - 1.0));
  };
  for (const auto* r : {&calm, &left_out, &averaged}) {
    std::printf("mass %.3f kg, mode %.2f Hz, delay %.0f us, residual %.2f dB\n", r->fit.model.moving_mass_kg(),
                r->fit.resonance_hz, 1e6 * r->fit.model.delay_s, r->fit.rms_db);
  }
  EXPECT_EQ(calm.disturbance, std::vector<int>(7, 0));
  // 20 stalls of 3 ticks in each of periods 2 and 4.
  EXPECT_EQ(left_out.disturbance, (std::vector<int>{0, 0, 60, 0, 60, 0, 0}));
  EXPECT_LT(off(left_out), 0.05);
  EXPECT_NEAR(left_out.fit.model.delay_s, calm.fit.model.delay_s, 1e-3);
  EXPECT_GT(off(averaged), off(left_out));
  EXPECT_GT(averaged.fit.rms_db, left_out.fit.rms_db);
}

// Which periods are averaged: the undisturbed ones while there are two; else the least disturbed.
TEST(Identify, TheUndisturbedPeriodsAreAveragedOrElseTheLeastDisturbed) {
  using V = std::vector<char>;
  EXPECT_EQ(calibrate::averaged_periods({0, 0, 3, 0, 1, 0, 0}, 1), (V{0, 1, 0, 1, 0, 1, 1}));
  EXPECT_EQ(calibrate::averaged_periods({9, 4, 3, 0, 1, 5, 1}, 1), (V{0, 0, 0, 1, 1, 0, 1}));
  EXPECT_EQ(calibrate::averaged_periods({0, 2, 2, 2}, 1), (V{0, 1, 1, 1}));
  EXPECT_EQ(calibrate::averaged_periods({0, 0, 0}, 1), (V{0, 1, 1}));
}
