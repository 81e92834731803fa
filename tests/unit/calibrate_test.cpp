#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>
#include <vector>

#include "tribo/calibrate/breakaway.hpp"
#include "tribo/calibrate/run.hpp"
#include "tribo/calibrate/pitch.hpp"
#include "tribo/params/params.hpp"
#include "tribo/control/axis_controller.hpp"
#include "tribo/plant/config.hpp"
#include "tribo/plant/virtual_plant.hpp"
#include "closed_loop.hpp"
#include "tribo/monitor/strokes.hpp"

using namespace tribo;
using namespace tribo::calibrate;

namespace {
// The realistic scenario of config/ballscrew.yaml.
Params ballscrew() {
  Params p;
  load_params_yaml(std::string(TRIBO_SOURCE_DIR) + "/config/ballscrew.yaml", p);
  return p;
}

BreakawayConfig scan_config(const Params& p, int positions, int repeats) {
  BreakawayConfig c;
  c.start_m = p.plant.initial_position_m;
  c.period_m = p.plant.ballscrew_pitch_m;
  c.positions = positions;
  c.repeats = repeats;
  c.travel_min_m = p.plant.travel_min_m;
  c.travel_max_m = p.plant.travel_max_m;
  return c;
}
}  // namespace

TEST(BreakawayScan, MeasuresTheRealisticProfileWithinThreePercentInEachDirection) {
  const Params p = ballscrew();
  const ProfileSet truth = plant_profile(p.plant);
  plant::VirtualPlant emu(plant::emulator_config_from(p.plant, p.rt.period_s), truth, p.plant.initial_position_m, 100e-6);
  BreakawayScan scan(scan_config(p, 50, 2));
  const double t = run_scan(scan, emu, RunLimits{2000.0});
  ASSERT_FALSE(scan.failed()) << scan.failure();
  EXPECT_EQ(scan.count(), 220u) << "50 x 2 each way, and a slow ramp each way at every fifth position";
  const ProfileError e = compare_profiles(scan.profile(), truth, p.plant.c * p.plant.static_ratio);
  std::printf("[figure] breakaway scan, 50 positions x 2 repeats: %.1f s of table time, RMS error forward %.2f %%, "
              "backward %.2f %%\n", t, 100 * e.forward_rms_rel, 100 * e.backward_rms_rel);
  EXPECT_LT(e.forward_rms_rel, 0.03);
  EXPECT_LT(e.backward_rms_rel, 0.03);
}

namespace {
struct ScanResult {
  ProfileError error;
  double median_presliding_m = std::nan("");
  std::size_t count = 0;
};

// The scan on the plant of p (the emulator on a virtual clock), by the ramp (hold 0) or the staircase.
BreakawayScan scan_plant(const Params& p, int positions, int repeats, double step_hold_s) {
  plant::VirtualPlant emu(plant::emulator_config_from(p.plant, p.rt.period_s), plant_profile(p.plant), p.plant.initial_position_m, 100e-6);
  BreakawayConfig c = scan_config(p, positions, repeats);
  c.step_hold_s = step_hold_s;
  BreakawayScan scan(c);
  run_scan(scan, emu, RunLimits{2000.0});
  return scan;
}

// The settings into the parameters as `--config presliding.yaml` sets them (full precision here).
void apply(const PreslidingSettings& s, Params& p) {
  for (const auto& [key, value] : s.controller_keys()) {
    std::ostringstream assignment;
    assignment.precision(17);
    assignment << "controller." << key << "=" << value;
    set_param(assignment.str(), p);
  }
}

// The scan of 50 positions x 2 repeats on a scenario, by the ramp (hold 0) or the staircase.
ScanResult scan_scenario(const char* file, double step_hold_s) {
  Params p;
  load_params_yaml(std::string(TRIBO_SOURCE_DIR) + "/config/" + file, p);
  validate(p);
  const ProfileSet truth = plant_profile(p.plant);
  const BreakawayScan scan = scan_plant(p, 50, 2, step_hold_s);
  EXPECT_FALSE(scan.failed()) << file << ": " << scan.failure();
  ScanResult r;
  if (scan.failed()) return r;
  r.count = scan.count();
  r.error = compare_profiles(scan.profile(), truth, p.plant.c * p.plant.static_ratio);
  std::vector<double> travel;
  for (std::size_t i = 0; i < scan.count(); ++i) travel.push_back(scan.measurements()[i].presliding_m);
  std::sort(travel.begin(), travel.end());
  r.median_presliding_m = travel[travel.size() / 2];
  return r;
}
}  // namespace

// A contact with presliding (LuGre, 2 um of elastic travel at 60 N on the ballscrew) reaches the ramp's 2 um of
// motion before it breaks away: the ramp reads the spring. The staircase tells a step the table comes to rest after
// (elastic) from one it slides in, and measures the profile as on a rigid contact, with the travel before it.
TEST(BreakawayScan, TheStaircaseMeasuresThroughPreslidingWhereTheRampReadsTheSpring) {
  const ScanResult ramp = scan_scenario("ballscrew-lugre.yaml", 0.0);
  const ScanResult steps = scan_scenario("ballscrew-lugre.yaml", 0.05);
  const ScanResult rigid = scan_scenario("ballscrew.yaml", 0.05);
  std::printf("[figure] LuGre ballscrew, 50 positions x 2: ramp RMS error %.1f / %.1f %%, staircase %.2f / %.2f %% "
              "(presliding travel, median, %.1f um); Coulomb ballscrew, staircase %.2f / %.2f %%\n",
              100 * ramp.error.forward_rms_rel, 100 * ramp.error.backward_rms_rel, 100 * steps.error.forward_rms_rel,
              100 * steps.error.backward_rms_rel, 1e6 * steps.median_presliding_m, 100 * rigid.error.forward_rms_rel,
              100 * rigid.error.backward_rms_rel);
  EXPECT_GT(ramp.error.forward_rms_rel, 0.3) << "the ramp's failure this test is about";
  EXPECT_EQ(steps.count, 200u);
  EXPECT_LT(steps.error.forward_rms_rel, 0.05);
  EXPECT_LT(steps.error.backward_rms_rel, 0.05);
  // The elastic travel before breakaway: micrometres on this contact (LuGre's -d ln(1 - F/F_s) near F_s, with
  // d = 2 um), none on the rigid one.
  EXPECT_GT(steps.median_presliding_m, 4e-6);
  EXPECT_LT(steps.median_presliding_m, 100e-6);
  EXPECT_LT(rigid.error.forward_rms_rel, 0.03);
  EXPECT_LT(rigid.error.backward_rms_rel, 0.03);
  EXPECT_LT(rigid.median_presliding_m, 1e-6);
}

namespace {
// The paper's LuGre table (config/paper-lugre.yaml) scanned by the staircase at its segments' centres, 100
// positions (its 10 mm steps) x 1.
struct PaperLugreScan {
  Params p;
  ProfileSet truth;
  BreakawayScan scan;
};
PaperLugreScan scan_paper_lugre(double step_hold_s, const char* seed = nullptr) {
  Params p;
  load_params_yaml(std::string(TRIBO_SOURCE_DIR) + "/config/paper-lugre.yaml", p);
  if (seed != nullptr) set_param(std::string("plant.seed=") + seed, p);
  validate(p);
  const ProfileSet truth = plant_profile(p.plant);
  plant::VirtualPlant emu(plant::emulator_config_from(p.plant, p.rt.period_s), truth, p.plant.initial_position_m,
                          100e-6);
  BreakawayConfig c = scan_config(p, 100, 1);
  c.start_m = 0.005;
  c.period_m = 1.0;
  c.step_hold_s = step_hold_s;
  BreakawayScan scan(c);
  run_scan(scan, emu, RunLimits{4000.0});
  return PaperLugreScan{p, truth, scan};
}

// The scan finished, every ramp measured, and the profile within 5 % RMS of the truth each way.
void expect_profile_within_five_percent(const PaperLugreScan& r, const char* what) {
  ASSERT_FALSE(r.scan.failed()) << r.scan.failure();
  EXPECT_EQ(r.scan.count(), 200u);
  const ProfileError e = compare_profiles(r.scan.profile(), r.truth, r.p.plant.c * r.p.plant.static_ratio);
  std::printf("[figure] paper's LuGre table%s, staircase of 100 positions: RMS error %.2f / %.2f %%\n", what,
              100 * e.forward_rms_rel, 100 * e.backward_rms_rel);
  EXPECT_LT(e.forward_rms_rel, 0.05);
  EXPECT_LT(e.backward_rms_rel, 0.05);
}
}  // namespace

// The paper's LuGre table (config/paper-lugre.yaml) creeps 2-7 mm before it slides, on a profile whose level
// jumps every 10 mm segment by up to half: held at the segments' centres, its ramps broke away in the neighbours
// (17.9 / 16.2 % RMS off). Held where the last travel that way ends at the centre, every segment reads its own.
TEST(BreakawayScan, TheStaircaseHoldsTheTableWhereItsPreslidingTravelEndsAtTheSegmentsCentre) {
  const PaperLugreScan r = scan_paper_lugre(0.05);
  expect_profile_within_five_percent(r, "");
  const BreakawayScan& scan = r.scan;
  // Each breakaway within its segment: where it was held plus the travel it crept.
  int outside = 0;
  for (std::size_t i = 0; i < scan.count(); ++i) {
    const Breakaway& b = scan.measurements()[i];
    const double at = b.x_m + b.direction * b.presliding_m;
    const double centre = scan.config().start_m + b.position * scan.segment_m();
    outside += std::fabs(at - centre) > 0.5 * scan.segment_m() ? 1 : 0;
  }
  EXPECT_LE(outside, 4) << "of 200 breakaways broke away outside their segment";
}

// The paper's LuGre table drawn with plant.seed=6 has a 34 N segment before a 72 N one: the forward staircase broke
// away at 34 N, slid into the next segment within one step and stuck there, which the step's end took for rest; it
// read 69 N for 34 (7.81 % RMS off forward). Past the segment's far edge, where the travel is under half a segment,
// the table has slid.
TEST(BreakawayScan, TheStaircaseTakesATableThatLeftItsSegmentForASlide) {
  expect_profile_within_five_percent(scan_paper_lugre(0.05, "6"), ", plant.seed=6");
}

// Held 0.2 s (steps of 8 N), the paper's LuGre table slides within a step into a segment of a higher level and
// sticks there, which the step's end took for rest: it crept on 22 mm, read 76 N for 58, coasted 110 mm and the
// scan stopped at a move that did not arrive. Half a segment within one step is a slide.
TEST(BreakawayScan, AStaircaseStepThatCoversHalfASegmentIsASlide) {
  const auto [p, truth, scan] = scan_paper_lugre(0.2);
  ASSERT_FALSE(scan.failed()) << scan.failure();
  EXPECT_EQ(scan.count(), 200u);
  std::vector<double> ratio;
  for (std::size_t i = 0; i < scan.count(); ++i) {
    const Breakaway& b = scan.measurements()[i];
    ratio.push_back(std::fabs(b.force_n) / truth.forward.at(scan.config().start_m + b.position * scan.segment_m()));
  }
  std::sort(ratio.begin(), ratio.end());
  std::printf("[figure] paper's LuGre table, staircase held 0.2 s: breakaway over the segment's level, median %.3f\n",
              ratio[ratio.size() / 2]);
  EXPECT_GT(ratio[ratio.size() / 2], 0.9);
  EXPECT_LT(ratio[ratio.size() / 2], 1.05);
}

// A two-mass ballscrew read at the motor (config/ballscrew-two-mass.yaml): the ramp winds the screw up, F / k, up
// to 17 um at the breakaway, before the table moves. A 2 um threshold lies inside that and reads the winding, and
// the scan counts those ramps; a threshold above it reads the breakaway at the force the creep became a slide.
TEST(BreakawayScan, OnATwoMassAxisTheRampReadsTheBreakawayOnceItsThresholdExceedsTheScrewsWindUp) {
  Params p = ballscrew();
  load_params_yaml(std::string(TRIBO_SOURCE_DIR) + "/config/ballscrew-two-mass.yaml", p);
  validate(p);
  const ProfileSet truth = plant_profile(p.plant);
  auto scan_with = [&](double threshold_m) {
    plant::VirtualPlant emu(plant::emulator_config_from(p.plant, p.rt.period_s), truth, p.plant.initial_position_m,
                            100e-6);
    BreakawayConfig c = scan_config(p, 50, 2);
    c.motion_threshold_m = threshold_m;
    BreakawayScan scan(c);
    run_scan(scan, emu, RunLimits{2000.0});
    EXPECT_FALSE(scan.failed()) << scan.failure();
    return scan;
  };
  const BreakawayScan inside = scan_with(2e-6), beyond = scan_with(3e-5);
  const ProfileError in_err = compare_profiles(inside.profile(), truth, 1.0);
  const ProfileError out_err = compare_profiles(beyond.profile(), truth, 1.0);
  std::printf("[figure] two-mass ballscrew, ramp: 2 um threshold %.1f / %.1f %% (%zu of %zu ramps crept through), "
              "30 um %.2f / %.2f %% (%zu)\n", 100 * in_err.forward_rms_rel, 100 * in_err.backward_rms_rel,
              inside.creeps(), inside.count(), 100 * out_err.forward_rms_rel, 100 * out_err.backward_rms_rel,
              beyond.creeps());
  EXPECT_GT(in_err.forward_rms_rel, 0.3) << "the winding read as the breakaway";
  EXPECT_GT(inside.creeps(), inside.count() / 2) << "and the scan says so";
  EXPECT_LT(out_err.forward_rms_rel, 0.05);
  EXPECT_LT(out_err.backward_rms_rel, 0.05);
  EXPECT_LT(beyond.creeps(), inside.creeps());
}

// A ramp that starts at 0.8 of the last breakaway as a step rings a two-mass axis's mode (the motor side on the
// screw against the stuck table) up to twice that step, and the table breaks away through the ring, early: one ramp
// in three read 10-14 N low in 8 of the 50 forward segments. Reached over rise_s the repeats agree, and the median
// of each segment's three drops what is left.
TEST(BreakawayScan, OnATwoMassAxisTheRampRisesToItsStartWithoutRingingTheTableLoose) {
  Params p = ballscrew();
  load_params_yaml(std::string(TRIBO_SOURCE_DIR) + "/config/ballscrew-two-mass.yaml", p);
  validate(p);
  const ProfileSet truth = plant_profile(p.plant);
  auto worst_off_median = [&](double rise_s, ProfileError& err) {
    plant::VirtualPlant emu(plant::emulator_config_from(p.plant, p.rt.period_s), truth, p.plant.initial_position_m,
                            100e-6);
    BreakawayConfig c = scan_config(p, 50, 3);
    c.motion_threshold_m = 3e-5;
    c.rise_s = rise_s;
    c.rate_check_every = 0;  // the medians as they are read
    BreakawayScan scan(c);
    run_scan(scan, emu, RunLimits{2000.0});
    EXPECT_FALSE(scan.failed()) << scan.failure();
    const ProfileSet measured = scan.profile();
    // The shape, at the level the observer's c^ fits (the ramp reads the level 1-2 % high on this axis).
    const double level = (measured.forward.mean_n() + measured.backward.mean_n()) /
                         (truth.forward.mean_n() + truth.backward.mean_n());
    err = compare_profiles(measured, truth, level);
    double worst = 0.0;
    for (std::size_t i = 0; i < scan.count(); ++i) {
      const Breakaway& b = scan.measurements()[i];
      const FrictionProfile& f = b.direction > 0 ? measured.forward : measured.backward;
      worst = std::max(worst, std::fabs(std::fabs(b.force_n) - f.value_of_segment(b.position)));
    }
    return worst;
  };
  ProfileError stepped_err, risen_err;
  const double stepped = worst_off_median(0.0, stepped_err), risen = worst_off_median(0.05, risen_err);
  std::printf("[figure] two-mass ballscrew, 3 ramps each way: worst ramp off its segment's median %.1f N with a "
              "step to the start, %.1f N risen over 50 ms; profile's shape %.2f / %.2f %% against %.2f / %.2f %%\n",
              stepped, risen, 100 * stepped_err.forward_rms_rel, 100 * stepped_err.backward_rms_rel,
              100 * risen_err.forward_rms_rel, 100 * risen_err.backward_rms_rel);
  EXPECT_GT(stepped, 5.0) << "the step rings the table loose";
  EXPECT_LT(risen, 2.0);
  EXPECT_LT(risen_err.forward_rms_rel, 0.015);
  EXPECT_LT(risen_err.backward_rms_rel, 0.015);
}

// The ramp reads the breakaway late, by C r^(2/3) at the rate r: the rigid ballscrew's level 0.47 N high at 40 N/s
// and 0.18 N at 10 (0.47 x (1/4)^(2/3) = 0.19), the two-mass axis's 1.1 N and 0.45 N. One slow ramp each way at every
// fifth position measures C; the profile is taken to zero rate.
TEST(BreakawayScan, SlowRampsAtEveryFifthPositionTakeTheLevelToZeroRate) {
  for (const bool two_mass : {false, true}) {
    SCOPED_TRACE(two_mass ? "two-mass ballscrew" : "rigid ballscrew");
    Params p = ballscrew();
    if (two_mass) load_params_yaml(std::string(TRIBO_SOURCE_DIR) + "/config/ballscrew-two-mass.yaml", p);
    validate(p);
    const ProfileSet truth = plant_profile(p.plant);
    auto level_error_n = [&](int every, BreakawayScan::LevelBias& bias) {
      plant::VirtualPlant emu(plant::emulator_config_from(p.plant, p.rt.period_s), truth,
                              p.plant.initial_position_m, 100e-6);
      BreakawayConfig c = scan_config(p, 50, 3);
      c.motion_threshold_m = two_mass ? 3e-5 : 2e-6;
      c.rate_check_every = every;
      BreakawayScan scan(c);
      run_scan(scan, emu, RunLimits{2000.0});
      EXPECT_FALSE(scan.failed()) << scan.failure();
      bias = scan.level_bias();
      const ProfileSet m = scan.profile();
      return std::max(std::fabs(m.forward.mean_n() - truth.forward.mean_n()),
                      std::fabs(m.backward.mean_n() - truth.backward.mean_n()));
    };
    BreakawayScan::LevelBias none, checked;
    const double raw = level_error_n(0, none), corrected = level_error_n(5, checked);
    std::printf("[figure] %s: level off by %.2f N at 40 N/s, %.2f N taken to zero rate (bias %.2f / %.2f N from "
                "%d checks)\n", two_mass ? "two-mass ballscrew" : "rigid ballscrew", raw, corrected,
                checked.forward_n, checked.backward_n, checked.checks);
    EXPECT_EQ(none.checks, 0);
    EXPECT_EQ(checked.checks, 10);
    EXPECT_GT(raw, 0.3) << "the ramp reads late";
    EXPECT_LT(corrected, 0.5 * raw);
    EXPECT_GT(checked.forward_n, 0.0);
    EXPECT_GT(checked.backward_n, 0.0);
  }
}

// Where the ramp reads no breakaway the law could describe (the paper's LuGre table, 0.55 mm of presliding: the ramp
// reads the spring, 0.3 N for 30-80 N), the slow ramps read far below the scan's and the level is left as read
// rather than taken below zero.
TEST(BreakawayScan, TheLevelsRateCheckIsRefusedWhereTheRampReadsTheContactsSpring) {
  Params p;
  load_params_yaml(std::string(TRIBO_SOURCE_DIR) + "/config/paper-lugre.yaml", p);
  validate(p);
  const ProfileSet truth = plant_profile(p.plant);
  plant::VirtualPlant emu(plant::emulator_config_from(p.plant, p.rt.period_s), truth, 0.05, 100e-6);
  BreakawayConfig c = scan_config(p, 10, 1);
  c.start_m = 0.05;
  c.period_m = 1.0;
  BreakawayScan scan(c);
  run_scan(scan, emu, RunLimits{600.0});
  ASSERT_FALSE(scan.failed()) << scan.failure();
  const BreakawayScan::LevelBias bias = scan.level_bias();
  EXPECT_EQ(bias.checks, 4);
  EXPECT_FALSE(bias.plausible);
  EXPECT_EQ(bias.forward_n, 0.0);
  const ProfileSet m = scan.profile();  // every value positive, as a profile must be
  EXPECT_GT(*std::min_element(m.forward.values_n().begin(), m.forward.values_n().end()), 0.0);
}

// The contact's presliding distance d = F / sigma0 (issue 27: the staircase read its travel, 4.1 mm where d was
// about 0.6 mm): the elastic steps follow LuGre's loading curve x = -d ln(1 - F / F_b), and the fit through them
// reads d where the travel at the last step is several times it.
TEST(BreakawayScan, TheStaircaseReadsTheContactsPreslidingDistanceNotItsTravel) {
  for (const char* file : {"ballscrew-lugre.yaml", "paper-lugre.yaml"}) {
    SCOPED_TRACE(file);
    Params p;
    load_params_yaml(std::string(TRIBO_SOURCE_DIR) + "/config/" + file, p);
    validate(p);
    const double d = plant::presliding_distance_m(p.plant);
    const BreakawayScan scan = scan_plant(p, 10, 1, 0.05);
    ASSERT_FALSE(scan.failed()) << scan.failure();
    const double contact = median_contact_m(scan), travel = median_presliding_m(scan);
    std::printf("[figure] %s: contact distance %.3g m (true %.3g), travel at the last elastic step %.3g m\n", file,
                contact, d, travel);
    EXPECT_NEAR(contact, d, 0.25 * d);
    EXPECT_GT(travel, 2.0 * d) << "the travel this fit replaces";
  }
}

// From calibration to control on the LuGre ballscrew: the staircase's presliding travel gives the gate and the
// bristle (presliding_settings), and the preset with them and the measured profile keeps every stroke end within
// 10 um without hunting.
TEST(BreakawayScan, ThePreslidingTravelGivesControllerSettingsThatEndEveryStrokeWithoutHunting) {
  Params p;
  load_params_yaml(std::string(TRIBO_SOURCE_DIR) + "/config/ballscrew-lugre.yaml", p);
  load_params_yaml(std::string(TRIBO_SOURCE_DIR) + "/config/controller-robust.yaml", p);
  validate(p);
  const BreakawayScan scan = scan_plant(p, 25, 1, 0.05);
  ASSERT_FALSE(scan.failed()) << scan.failure();
  const double threshold = scan.config().motion_threshold_m;
  const PreslidingSettings s = presliding_settings(median_presliding_m(scan), threshold, 0.05);
  ASSERT_FALSE(s.rigid);
  ASSERT_GT(s.bristle_m, 0.0);
  EXPECT_EQ(s.elastic_m, median_presliding_m(scan)) << "the push positions inside the measured travel";
  EXPECT_DOUBLE_EQ(s.rest_speed_mps, threshold / 0.05) << "at rest as the staircase counts it";
  const PreslidingSettings none = presliding_settings(0.0, threshold, 0.05);
  EXPECT_TRUE(none.rigid) << "no travel: a rigid contact";
  EXPECT_EQ(none.bristle_m, 0.0) << "a rigid contact: no bristle";
  EXPECT_EQ(none.elastic_m, 0.0) << "and no elastic push";
  apply(s, p);
  EXPECT_EQ(p.controller.axis.standstill.elastic_m, s.elastic_m);
  validate(p);
  // The controller uses the profile the staircase measured, as a user would.
  const test::LoopRun::Ends ends = test::closed_loop(p, plant_profile(p.plant), scan.profile()).ends();
  EXPECT_EQ(ends.hunting, 0u) << ends.mean_reversals << " reversals per dwell";
  EXPECT_LT(ends.worst_end_error_m, 10e-6);
  const std::size_t strokes = ends.strokes;
  std::printf("[figure] staircase travel %.1f um -> gate %.1f um, bristle %.2f um; %zu strokes\n",
              1e6 * median_presliding_m(scan), 1e6 * s.adapt_after_m, 1e6 * s.bristle_m, strokes);
  EXPECT_GT(strokes, 8u);
}

// On the paper's table with LuGre friction (0.55 mm of presliding at the profile's mean) the stroke ends 0.4-1.2 mm
// off with the gate and bristle alone: the table settles against the contact's spring, and a breakaway push aimed
// at 1 um hunts there. With the whole of the settings the stand-still push positions inside the travel: every
// stroke within 10 um, no dwell hunting, c^ within 10 %, and a third of the constant scheme's friction error.
TEST(BreakawayScan, OnThePapersLuGreTableTheSettingsPositionInsideThePresliding) {
  Params p;
  load_params_yaml(std::string(TRIBO_SOURCE_DIR) + "/config/paper-lugre.yaml", p);
  validate(p);
  Params constant = p;
  constant.controller.axis.scheme = Scheme::constant;
  load_params_yaml(std::string(TRIBO_SOURCE_DIR) + "/config/controller-robust.yaml", p);
  const BreakawayScan scan = scan_plant(p, 10, 1, 0.05);
  ASSERT_FALSE(scan.failed()) << scan.failure();
  const PreslidingSettings s = presliding_settings(median_presliding_m(scan), scan.config().motion_threshold_m, 0.05);
  ASSERT_FALSE(s.rigid);
  apply(s, p);
  validate(p);
  // The paper's profile has 100 segments of 1 cm; ten positions measure the travel, not the profile: the
  // controller keeps the scenario's (profile: plant).
  const test::LoopRun run = test::closed_loop(p, plant_profile(p.plant), controller_profile(p));
  const test::LoopRun::Ends ends = run.ends();
  Params gate_and_bristle = p;
  gate_and_bristle.controller.axis.standstill.elastic_m = 0.0;
  const test::LoopRun::Ends without =
      test::closed_loop(gate_and_bristle, plant_profile(p.plant), controller_profile(p)).ends();
  const double constant_n =
      test::closed_loop(constant, plant_profile(p.plant), controller_profile(constant)).figures().friction_error_moving_n;
  std::printf("[figure] paper's LuGre table: travel %.2f mm; worst stroke end %.2f um (without the elastic push "
              "%.0f um), %zu of %zu dwells hunting, c^ drift <= %.1f %%, friction error %.2f N (constant scheme "
              "%.2f N)\n",
              1e3 * median_presliding_m(scan), 1e6 * ends.worst_end_error_m, 1e6 * without.worst_end_error_m,
              ends.hunting, ends.strokes, 100 * ends.worst_drift, run.figures().friction_error_moving_n, constant_n);
  ASSERT_GT(ends.strokes, 8u);
  EXPECT_LT(ends.worst_end_error_m, 10e-6);
  EXPECT_EQ(ends.hunting, 0u) << ends.mean_reversals << " reversals per dwell";
  EXPECT_LT(ends.worst_drift, 0.10);
  EXPECT_LT(run.figures().friction_error_moving_n, constant_n / 3.0);
  EXPECT_GT(without.worst_end_error_m, 100e-6) << "the elastic push is what takes the last of the error";
}

// On a rigid contact the staircase finds no travel, the settings take the bristle off, and the preset with them
// and the measured profile does no worse than the paper's defaults with the true profile (it was 5.6 against 4.0 N
// of friction error with the preset's bristle).
TEST(BreakawayScan, OnARigidContactTheSettingsTakeTheBristleOffAndThePresetIsNoWorseThanTheDefaults) {
  Params p;
  load_params_yaml(std::string(TRIBO_SOURCE_DIR) + "/config/ballscrew.yaml", p);
  validate(p);
  const Params defaults = p;
  load_params_yaml(std::string(TRIBO_SOURCE_DIR) + "/config/controller-robust.yaml", p);
  const BreakawayScan scan = scan_plant(p, 50, 2, 0.05);
  ASSERT_FALSE(scan.failed()) << scan.failure();
  const PreslidingSettings s =
      presliding_settings(median_presliding_m(scan), scan.config().motion_threshold_m, 0.05);
  ASSERT_TRUE(s.rigid);
  apply(s, p);
  validate(p);
  const double preset_n = test::closed_loop(p, plant_profile(p.plant), scan.profile()).figures().friction_error_moving_n;
  const double paper_n =
      test::closed_loop(defaults, plant_profile(p.plant), controller_profile(defaults)).figures().friction_error_moving_n;
  std::printf("[figure] rigid ballscrew: preset + calibrated settings %.2f N, the paper's defaults %.2f N\n", preset_n,
              paper_n);
  EXPECT_LE(preset_n, paper_n);
}

namespace {
BreakawayScan blocked_scan(int blocked_segment) {
  // One segment of 10 holds 900 N: beyond the 300 N limit.
  std::vector<double> v(10, 50.0);
  v[static_cast<std::size_t>(blocked_segment)] = 900.0;
  plant::EmulatorConfig cfg;
  cfg.table.mass_kg = 20.0;
  plant::VirtualPlant emu(cfg, ProfileSet::symmetric(FrictionProfile(0.005, 0.0, v)), 0.00025, 100e-6);
  BreakawayConfig c;
  c.start_m = 0.00025;
  c.positions = 10;
  c.repeats = 1;
  BreakawayScan scan(c);
  run_scan(scan, emu, RunLimits{600.0});
  return scan;
}
}  // namespace

TEST(BreakawayScan, StopsAtZeroForceWhenTheTableDoesNotBreakAwayUpToTheLimit) {
  BreakawayScan scan = blocked_scan(0);
  ASSERT_TRUE(scan.failed());
  EXPECT_NE(std::string(scan.failure()).find("no breakaway up to the force limit"), std::string::npos) << scan.failure();
  EXPECT_EQ(scan.count(), 0u);
  EXPECT_EQ(scan.step(1000.0, 0.0, 0.0, 0.0), 0.0) << "zero force once stopped";
}

TEST(BreakawayScan, KeepsItsMeasurementsWhenAMoveCannotArrive) {
  BreakawayScan scan = blocked_scan(6);  // the table stops dead at the boundary into segment 6
  ASSERT_TRUE(scan.failed());
  EXPECT_NE(std::string(scan.failure()).find("did not arrive"), std::string::npos) << scan.failure();
  EXPECT_EQ(scan.current_position(), 6);
  EXPECT_EQ(scan.count(), 16u) << "positions 0..5, one ramp each way and the rate checks of 0 and 3, kept";
  EXPECT_NEAR(std::fabs(scan.measurements()[0].force_n), 50.0, 1.0);
  EXPECT_EQ(scan.step(1000.0, 0.003, 0.0, 0.0), 0.0) << "zero force once stopped";
  EXPECT_THROW(scan.profile(), std::logic_error) << "no profile from an unfinished scan";
}

TEST(BreakawayScan, RefusesToRunWhenThePositionNoiseHidesMotion) {
  Params p = ballscrew();
  p.plant.position_noise_m = 5e-6;  // the motion threshold is 2 um
  plant::VirtualPlant emu(plant::emulator_config_from(p.plant, p.rt.period_s), plant_profile(p.plant), p.plant.initial_position_m, 100e-6);
  BreakawayScan scan(scan_config(p, 10, 1));
  run_scan(scan, emu, RunLimits{60.0});
  ASSERT_TRUE(scan.failed());
  EXPECT_NE(std::string(scan.failure()).find("noise"), std::string::npos) << scan.failure();
  EXPECT_EQ(scan.count(), 0u);
}

TEST(BreakawayScan, StopsWhenTheTableIsOutsideTheSoftTravelLimits) {
  const Params p = ballscrew();
  plant::VirtualPlant emu(plant::emulator_config_from(p.plant, p.rt.period_s), plant_profile(p.plant), 0.2, 100e-6);
  BreakawayConfig c = scan_config(p, 10, 1);
  c.travel_max_m = 0.15;  // the scan's range fits, the table is beyond
  BreakawayScan scan(c);
  run_scan(scan, emu, RunLimits{10.0});
  ASSERT_TRUE(scan.failed());
  EXPECT_NE(std::string(scan.failure()).find("travel limit"), std::string::npos) << scan.failure();
  c.travel_max_m = 0.102;  // the range itself does not fit
  EXPECT_THROW(BreakawayScan{c}, std::invalid_argument);
}

TEST(PitchRun, FindsTheScrewPitchWithinOnePercentInEachDirection) {
  const Params p = ballscrew();
  for (int dir : {1, -1}) {
    plant::VirtualPlant emu(plant::emulator_config_from(p.plant, p.rt.period_s), plant_profile(p.plant), dir > 0 ? 0.05 : 0.25, 100e-6);
    PitchRunConfig c;
    c.direction = dir;
    c.distance_m = 0.05;
    c.travel_min_m = p.plant.travel_min_m;
    c.travel_max_m = p.plant.travel_max_m;
    PitchRun run(c);
    run_scan(run, emu, RunLimits{30.0});
    ASSERT_FALSE(run.failed()) << run.failure();
    const PitchEstimate e = estimate_pitch(run.samples(), 5e-6, 0.005, 1.5 * 0.005);
    std::printf("[figure] pitch run %+d: %.4f mm +- %.4f mm, peak correlation %.2f, %d peaks over %.1f mm\n", dir,
                e.period_m * 1e3, e.stderr_m * 1e3, e.peak_correlation, e.peaks, e.length_m * 1e3);
    EXPECT_NEAR(e.period_m, 0.005, 0.01 * 0.005);
    EXPECT_GT(e.peak_correlation, 0.5);
  }
}

// A plant whose commands are lost now and then, as the stall injector does it (tribo chaos --stall): for 1-40
// samples at random, 50-500 samples apart; the plant's watchdog applies zero force over those and the table slows.
class LosingPlant : public PlantInterface {
 public:
  LosingPlant(PlantInterface& plant, unsigned seed) : plant_(plant), random_(seed) { schedule(); }
  bool read(PlantReading& sample, double timeout_s) override {
    ++n_;
    return plant_.read(sample, timeout_s);
  }
  void write(double force_n, bool enable) override {
    const bool lose = n_ >= next_ && n_ < next_ + length_;
    if (n_ + 1 == next_ + length_) schedule();
    plant_.write(lose ? 0.0 : force_n, enable && !lose);
  }
  const char* why_not() const noexcept override { return plant_.why_not(); }
  std::optional<std::pair<ProfileSet, double>> truth() override { return plant_.truth(); }
  void publish_measured(const ProfileSet& profile) override { plant_.publish_measured(profile); }
  int losses = 0;

 private:
  void schedule() {
    next_ = n_ + std::uniform_int_distribution<long>(50, 500)(random_);
    length_ = std::uniform_int_distribution<long>(1, 40)(random_);
    ++losses;
  }
  PlantInterface& plant_;
  std::mt19937 random_;
  long n_ = 0, next_ = 0, length_ = 0;
};

// Issue 25: on a busy host the run is disturbed, and the disturbed stretches are left out of the analysis. Seven
// runs of random losses: each finds the pitch within 1 % and no less periodic than the whole run's velocity
// (measured: peaks 0.96-1.08 with the stretches left out, 0.62-0.83 without).
TEST(PitchRun, StretchesAfterLostCommandsAreLeftOutAndThePitchIsStillFound) {
  const Params p = ballscrew();
  for (unsigned seed = 1; seed <= 7; ++seed) {
    plant::VirtualPlant emu(plant::emulator_config_from(p.plant, p.rt.period_s), plant_profile(p.plant), 0.05, 100e-6);
    LosingPlant losing(emu, seed);
    PitchRunConfig c;
    c.distance_m = 0.1;
    c.travel_min_m = p.plant.travel_min_m;
    c.travel_max_m = p.plant.travel_max_m;
    PitchRun run(c);
    run_scan(run, losing, RunLimits{30.0});
    ASSERT_FALSE(run.failed()) << run.failure();
    const PitchEstimate e = estimate_pitch(run.samples(), 5e-6, 0.005, 1.5 * 0.005);
    std::vector<PitchSample> unmarked = run.samples();
    for (PitchSample& q : unmarked) q.disturbed = false;
    double whole_peak = 0.0;
    try {
      whole_peak = estimate_pitch(unmarked, 5e-6, 0.005, 1.5 * 0.005).peak_correlation;
    } catch (const std::invalid_argument&) {
      // no periodic part left in the whole run: peak 0
    }
    std::printf("[figure] seed %u: %d losses, %d disturbances left out %.1f of %.1f mm (recovery %.0f ms): %.4f mm, "
                "peak %.2f (the whole run's %.2f)\n",
                seed, losing.losses, e.disturbances, e.left_out_m * 1e3, e.length_m * 1e3,
                1e3 * recovery_time_s(run.samples()), e.period_m * 1e3, e.peak_correlation, whole_peak);
    EXPECT_GE(e.disturbances, 3);
    EXPECT_LT(e.left_out_m, 0.5 * e.length_m);
    EXPECT_NEAR(e.period_m, 0.005, 0.01 * 0.005);
    EXPECT_GE(e.peak_correlation, whole_peak);
  }
}

TEST(PitchRun, WithoutAPeriodicPartTheEstimateIsRefused) {
  Params p = ballscrew();
  p.plant.ballscrew_ripple = 0.0;
  plant::VirtualPlant emu(plant::emulator_config_from(p.plant, p.rt.period_s), plant_profile(p.plant), 0.05, 100e-6);
  PitchRunConfig c;
  c.distance_m = 0.05;
  PitchRun run(c);
  run_scan(run, emu, RunLimits{30.0});
  ASSERT_FALSE(run.failed()) << run.failure();
  EXPECT_THROW(estimate_pitch(run.samples(), 5e-6, 0.005, 1.5 * 0.005), std::invalid_argument);
}

TEST(BreakawayScan, TheObserverWithTheMeasuredProfileIsWithinTenPercentOfItWithTheTrueOne) {
  const Params p = ballscrew();
  const ProfileSet truth = plant_profile(p.plant);
  plant::VirtualPlant emu(plant::emulator_config_from(p.plant, p.rt.period_s), truth, p.plant.initial_position_m, 100e-6);
  BreakawayScan scan(scan_config(p, 50, 2));
  run_scan(scan, emu, RunLimits{2000.0});
  ASSERT_FALSE(scan.failed()) << scan.failure();
  for (const char* scheme : {"position", "asymmetric"}) {
    Params q = p;
    set_param(std::string("controller.scheme=") + scheme, q);
    const auto with_true = tribo::test::closed_loop(q, truth, truth).figures();
    const auto with_measured = tribo::test::closed_loop(q, truth, scan.profile()).figures();
    std::printf("[figure] %s observer, true vs measured profile: friction error %.3f vs %.3f N, tracking RMS %.3f vs "
                "%.3f mm\n", scheme, with_true.friction_error_moving_n, with_measured.friction_error_moving_n,
                1e3 * with_true.tracking_rms_m, 1e3 * with_measured.tracking_rms_m);
    EXPECT_NEAR(with_measured.friction_error_moving_n / with_true.friction_error_moving_n, 1.0, 0.10) << scheme;
    EXPECT_NEAR(with_measured.tracking_rms_m / with_true.tracking_rms_m, 1.0, 0.10) << scheme;
  }
}
