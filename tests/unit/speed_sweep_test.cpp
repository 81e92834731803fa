// The speed sweep (calibrate/speed_sweep.hpp) against the plant emulator on a virtual clock, as `tribo calibrate
// speed --offline` runs it: tables of the family (tools/sim_family.hpp) whose speed curve is known, read back by the
// fit within the tolerances of issue 27.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "tools/sim_family.hpp"
#include "tribo/calibrate/breakaway.hpp"
#include "tribo/calibrate/run.hpp"
#include "tribo/calibrate/speed_curve_fit.hpp"
#include "tribo/calibrate/speed_sweep.hpp"
#include "tribo/plant/config.hpp"
#include "tribo/plant/virtual_plant.hpp"

using namespace tribo;
using namespace tribo::calibrate;

namespace {

// anchored: the fit's level from the controller's profile, as the tool does; else fitted too (from scratch).
std::vector<SpeedCurveFit> sweep_and_fit(const Params& p, SpeedSweep& sweep, bool anchored = true) {
  plant::VirtualPlant emu(plant::emulator_config_from(p.plant, p.rt.period_s), plant_profile(p.plant),
                          p.plant.initial_position_m, 100e-6);
  run_scan(sweep, emu, RunLimits{2000.0});
  EXPECT_FALSE(sweep.failed()) << sweep.failure();
  std::vector<SpeedPoint> forward, backward;
  for (const auto& r : sweep.runs()) {
    if (r.steady) (r.direction > 0 ? forward : backward).push_back({r.speed_mps, r.force_n});
  }
  const ProfileSet model = controller_profile(p);
  const double w0 = p.plant.initial_position_m - 0.01, w1 = p.plant.initial_position_m + 0.01;
  return {fit_speed_curve(forward, anchored ? window_mean_n(model.forward, w0, w1) : 0.0),
          fit_speed_curve(backward, anchored ? window_mean_n(model.backward, w0, w1) : 0.0)};
}

}  // namespace

TEST(SpeedSweep, OnTablesOfTheFamilyItReadsTheSpeedCurveWithinTheIssuesTolerances) {
  int judged = 0;
  for (const family::Table& t : family::draw(8, 1)) {
    if (!t.ballscrew) continue;  // the paper's 1 kg table: below, the stick-slip the sweep reports
    SCOPED_TRACE("table " + std::to_string(t.index));
    const Params p = family::plant_of(t);
    SpeedSweep sweep(family::sweep_config(p), p.plant.initial_position_m);
    const auto fits = sweep_and_fit(p, sweep);
    for (const SpeedCurveFit& f : fits) {
      EXPECT_NEAR(f.curve.sliding_ratio, t.sliding_ratio, 0.05);
      EXPECT_NEAR(f.curve.stribeck_speed_mps, t.stribeck_speed_mps, 0.25 * t.stribeck_speed_mps);
      // The issue's 0.5 N s/m (or 10 %), in each direction: with the window's change of speed from the encoder's
      // counts, m dv / T read b up to 1.3 N s/m off (met on one of these four).
      EXPECT_NEAR(f.curve.viscous_n_s_per_m, t.viscous_n_s_per_m, std::max(0.5, 0.1 * t.viscous_n_s_per_m));
    }
    ++judged;
  }
  EXPECT_GE(judged, 4);
}

// Each run's friction is the mean over the window's positions: on the family's rigid ballscrew table of seed 1
// (table 17: r 0.96, v_s 37.6 mm/s, b 7.2 N s/m, a lead's 15 % ripple) every steady run within 0.02 N of the
// table's own c f_s s(v) + b v over the window, and b within 0.2 N s/m each way. With a plain mean of the samples
// (the table slower where the ripple holds it: time is not distance) and each end's speed at an instant (which
// misses the loop's jitter), the worst run was 0.073 N off and b read 7.88 / 7.66.
TEST(SpeedSweep, EachRunReadsTheFrictionOverTheWindowsPositions) {
  const family::Table t = family::draw(20, 1)[17];
  ASSERT_TRUE(t.ballscrew && t.presliding_m == 0.0) << "seed 1's table 17 is no longer the rigid ballscrew";
  const Params p = family::plant_of(t);
  const SpeedSweepConfig c = family::sweep_config(p);
  SpeedSweep sweep(c, p.plant.initial_position_m);
  const auto fits = sweep_and_fit(p, sweep, false);
  const ProfileSet truth = plant_profile(p.plant);
  double worst = 0.0;
  for (const auto& r : sweep.runs()) {
    if (!r.steady) continue;
    const FrictionProfile& f = r.direction > 0 ? truth.forward : truth.backward;
    const double q = r.speed_mps / t.stribeck_speed_mps;
    const double expected = p.plant.c * window_mean_n(f, c.window_start_m, c.window_end_m) *
                                (t.sliding_ratio + (1.0 - t.sliding_ratio) * std::exp(-q * q)) +
                            t.viscous_n_s_per_m * r.speed_mps;
    EXPECT_NEAR(r.force_n, expected, 0.02) << "run at " << r.speed_mps << " m/s, direction " << r.direction;
    worst = std::max(worst, std::fabs(r.force_n - expected));
  }
  for (const SpeedCurveFit& fit : fits) EXPECT_NEAR(fit.curve.viscous_n_s_per_m, t.viscous_n_s_per_m, 0.2);
  std::printf("[figure] rigid ballscrew, b %.2f N s/m: runs within %.4f N of the table's friction, b %.2f / %.2f\n",
              t.viscous_n_s_per_m, worst, fits[0].curve.viscous_n_s_per_m, fits[1].curve.viscous_n_s_per_m);
}

// On the paper's 1 kg table with a steep dip (seed 1's table 0: r 0.65 over v_s 7.5 mm/s, rigid) every run below
// 20-30 mm/s sticks and slips, so the steady runs put v_s on their search's edge, a bound (12-15 mm/s); their slips
// cross the dip and read it within the issue's 25 % (fit_sweep_runs; 6.8 mm/s each way at the time of writing).
TEST(SpeedSweep, OnALightTableThatSticksAndSlipsTheSlipsReadTheStribeckSpeed) {
  const family::Table t = family::draw(20, 1)[0];
  ASSERT_TRUE(!t.ballscrew && t.presliding_m == 0.0 && t.stribeck_speed_mps < 0.01) << "seed 1's table 0 changed";
  const Params p = family::plant_of(t);
  SpeedSweep sweep(family::sweep_config(p), p.plant.initial_position_m);
  plant::VirtualPlant emu(plant::emulator_config_from(p.plant, p.rt.period_s), plant_profile(p.plant),
                          p.plant.initial_position_m, 100e-6);
  run_scan(sweep, emu, RunLimits{5000.0});
  ASSERT_FALSE(sweep.failed()) << sweep.failure();
  const ProfileSet truth = plant_profile(p.plant);
  for (int direction : {1, -1}) {
    SCOPED_TRACE(direction > 0 ? "forward" : "backward");
    std::vector<SpeedPoint> steady;
    for (const auto& r : sweep.runs()) {
      if (r.steady && r.direction == direction) steady.push_back({r.speed_mps, r.force_n});
    }
    const FrictionProfile& shape = direction > 0 ? truth.forward : truth.backward;
    const SpeedCurveFit runs_only = fit_speed_curve(
        steady, window_mean_n(shape, sweep.config().window_start_m, sweep.config().window_end_m));
    EXPECT_EQ(runs_only.stribeck_at_edge, -1) << "the steady runs alone give a bound";
    const SpeedCurveFit fit = fit_sweep_runs(sweep, direction, &shape);
    EXPECT_GT(fit.slip_points, 3);
    EXPECT_NEAR(fit.curve.stribeck_speed_mps, t.stribeck_speed_mps, 0.25 * t.stribeck_speed_mps);
    EXPECT_NEAR(fit.curve.sliding_ratio, t.sliding_ratio, 0.05);
    std::printf("[figure] paper table, v_s %.2f mm/s: the steady runs' bound %.2f, the slips %.2f mm/s (%d bins)\n",
                1e3 * t.stribeck_speed_mps, 1e3 * runs_only.curve.stribeck_speed_mps,
                1e3 * fit.curve.stribeck_speed_mps, fit.slip_points);
  }
}

TEST(SpeedSweep, RefusesARegionOutsideTheTravelAndSaysWhatToChange) {
  Params p;
  SpeedSweepConfig c;
  c.speeds_mps = {0.01, 0.1, 1.0};
  c.window_start_m = 0.0;
  c.window_end_m = 0.02;
  c.travel_min_m = -0.05;
  c.travel_max_m = 0.07;
  try {
    SpeedSweep sweep(c, 0.0);
    FAIL() << "accepted a region beyond the travel";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("a lower top speed"), std::string::npos) << e.what();
  }
  c.speeds_mps = {0.1, 0.01};
  EXPECT_THROW(SpeedSweep(c, 0.0), std::invalid_argument);
}

// The realistic ballscrew (config/ballscrew-lugre.yaml): its Stribeck speed, 2 mm/s, is the sweep's slowest run, so
// the runs see only the dip's tail, and their own level would be an extrapolation (106 N against the profile's 60,
// r 0.45, measured with an 8 Hz loop). Anchored to the profile the controller uses, the fit reads the curve.
TEST(SpeedSweep, WhereTheDipLiesBelowTheSlowestRunTheProfilesLevelAnchorsTheFit) {
  Params p;
  load_params_yaml(std::string(TRIBO_SOURCE_DIR) + "/config/ballscrew-lugre.yaml", p);
  validate(p);
  SpeedSweep sweep(family::sweep_config(p), p.plant.initial_position_m);
  for (const SpeedCurveFit& f : sweep_and_fit(p, sweep)) {
    EXPECT_NEAR(f.curve.sliding_ratio, p.plant.coulomb_ratio, 0.05);
    EXPECT_NEAR(f.curve.stribeck_speed_mps, p.plant.stribeck_velocity_mps, 0.25 * p.plant.stribeck_velocity_mps);
    EXPECT_NEAR(f.curve.viscous_n_s_per_m, p.plant.viscous_n_s_per_m, 0.1 * p.plant.viscous_n_s_per_m);
  }
}

// The contact's presliding distance from the slowest runs' reversals (calibrate::contact_distance_m): on the
// family's first eight tables of seeds 1 and 2 (0.2 to 4.9 mm of presliding on both bases, and rigid contacts)
// within 10 % of the true contact's distance at the level it is quoted at (d = F / sigma0), and a rigid contact
// under what the reversals resolve (20 um at 2 mm/s). The force's 1 - 1/e point alone read the ballscrew's
// millimetre contacts up to 20 % short (its lead's ripple moves the level the contact loads towards).
TEST(SpeedSweep, TheSlowestReversalsReadTheContactsPreslidingDistance) {
  int elastic = 0, rigid = 0;
  for (const std::uint64_t seed : {1u, 2u}) {
    for (const family::Table& t : family::draw(8, seed)) {
      SCOPED_TRACE("seed " + std::to_string(seed) + ", table " + std::to_string(t.index));
      const Params p = family::plant_of(t);
      SpeedSweep sweep(family::sweep_config(p), p.plant.initial_position_m);
      const auto fits = sweep_and_fit(p, sweep);
      const ProfileSet model = controller_profile(p);
      const double level = 0.5 * (fits[0].level_n + fits[1].level_n);
      const double d = contact_distance_m(sweep, level, &model);
      const double resolution = reversal_resolution_m(sweep, p.rt.period_s);
      EXPECT_NEAR(resolution, 20e-6, 1e-9);
      ASSERT_TRUE(std::isfinite(d));
      if (t.presliding_m > 0.0) {
        const double truth = level / p.plant.lugre_sigma0_n_per_m;
        std::printf("[figure] seed %u table %d: presliding %.4g mm at %.1f N, reversals read %.4g mm\n", unsigned(seed),
                    t.index, 1e3 * truth, level, 1e3 * d);
        EXPECT_NEAR(d, truth, 0.10 * truth);
        ++elastic;
      } else {
        EXPECT_LT(d, resolution);
        ++rigid;
      }
    }
  }
  EXPECT_GE(elastic, 10);
  EXPECT_GE(rigid, 2);
}

// The profile from scratch (calibrate::profile_from_runs): the slowest runs slide over four of the ballscrew's 5 mm
// leads, and the friction they read, taken to rest through the fitted curve and back through the contact's bristle,
// is the breakaway profile within the issue's 5 % RMS, on a rigid contact and on a millimetre one (the bristle alone
// smooths the lead's harmonics: 10 % off without undoing it). A window shorter than the period is refused.
TEST(SpeedSweep, TheSlowestRunsReadTheProfileFromScratch) {
  for (const int index : {1, 7}) {  // seed 1: 1.2 mm of presliding, rigid
    const family::Table t = family::draw(8, 1)[static_cast<std::size_t>(index)];
    ASSERT_TRUE(t.ballscrew);
    SCOPED_TRACE("table " + std::to_string(index));
    const Params p = family::plant_of(t);
    SpeedSweep sweep(family::sweep_config(p), p.plant.initial_position_m);
    const auto fits = sweep_and_fit(p, sweep, false);
    const SpeedCurveFit& f = fits[0];
    const SpeedCurveFit& b = fits[1];
    const ProfileSet truth = plant_profile(p.plant);
    const double d = contact_distance_m(sweep, 0.5 * (f.level_n + b.level_n));
    const double contact = d >= reversal_resolution_m(sweep, p.rt.period_s) ? d : 0.0;
    EXPECT_EQ(contact > 0.0, t.presliding_m > 0.0);
    const ProfileSet measured = profile_from_runs(sweep, truth.forward.period_m(), truth.forward.origin_m(), 50,
                                                  f.curve, b.curve, contact);
    const ProfileError e = compare_profiles(measured, truth);
    std::printf("[figure] table %d: profile from the runs %.2f / %.2f %% RMS\n", index, 100 * e.forward_rms_rel,
                100 * e.backward_rms_rel);
    EXPECT_LT(e.forward_rms_rel, 0.05);
    EXPECT_LT(e.backward_rms_rel, 0.05);
    if (contact > 0.0) {
      const ProfileError smoothed = compare_profiles(
          profile_from_runs(sweep, truth.forward.period_m(), truth.forward.origin_m(), 50, f.curve, b.curve), truth);
      EXPECT_GT(smoothed.forward_rms_rel, 2.0 * e.forward_rms_rel) << "the bristle's smoothing this undoes";
    }
    EXPECT_THROW(profile_from_runs(sweep, 0.05, 0.0, 50, f.curve, b.curve), std::invalid_argument)
        << "a 50 mm period over a 20 mm window";
  }
}

// On the paper's table (a 1 m period of 10 mm steps, 30-80 N) with 3.5 mm of presliding (seed 1's table 12), one
// run each way over the period at 50 mm/s, as the family reads it: the contact smooths each step over its distance
// at the runs' speed, a third of a segment, and the segments' means are taken back through the lag of such steps
// with the contact's distance in each (calibrate/src/contact.cpp) to within the issue's 5 % RMS (9.4 / 7.3 % with
// the smooth lag at the mean's distance and the harmonics above the upper half's median).
TEST(SpeedSweep, ARunAtSpeedReadsThePapersStepsThroughAMillimetreContact) {
  const family::Table t = family::draw(13, 1)[12];
  ASSERT_FALSE(t.ballscrew);
  ASSERT_GT(t.presliding_m, 3e-3);
  const Params p = family::plant_of(t);
  SpeedSweep sweep(family::sweep_config(p), p.plant.initial_position_m);
  const auto fits = sweep_and_fit(p, sweep, false);
  const double level = 0.5 * (fits[0].level_n + fits[1].level_n), d = contact_distance_m(sweep, level);
  ASSERT_GT(d, 0.5 * t.presliding_m);
  const ProfileSet truth = plant_profile(p.plant);
  const double period = truth.forward.period_m(), origin = truth.forward.origin_m();
  SpeedSweepConfig c = family::sweep_config(p);
  c.speeds_mps = {0.05};
  c.window_start_m = origin;
  c.window_end_m = origin + period;
  c.max_samples = static_cast<std::size_t>(4.0 * (period + 0.1) / 0.05 / p.rt.period_s) + 100000;
  SpeedSweep runs(c, p.plant.initial_position_m);
  plant::VirtualPlant emu(plant::emulator_config_from(p.plant, p.rt.period_s), plant_profile(p.plant),
                          p.plant.initial_position_m, 100e-6);
  run_scan(runs, emu, RunLimits{2000.0});
  ASSERT_FALSE(runs.failed()) << runs.failure();
  const ProfileError e =
      compare_profiles(profile_from_runs(runs, period, origin, 100, fits[0].curve, fits[1].curve, d, level), truth);
  std::printf("[figure] paper table, %.2f mm of presliding: profile from a run at 50 mm/s %.2f / %.2f %% RMS\n",
              1e3 * t.presliding_m, 100 * e.forward_rms_rel, 100 * e.backward_rms_rel);
  EXPECT_LT(e.forward_rms_rel, 0.05);
  EXPECT_LT(e.backward_rms_rel, 0.05);
}
