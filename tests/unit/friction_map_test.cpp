// The friction map (issue 27, common/friction_map.hpp): the paper's model as its flat case, the speed curve the
// plant and the controller share, the observer adapting the map's scale, and the family of tables tribo-sim judges
// the schemes on (tools/sim_family.hpp).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "tools/sim_family.hpp"
#include "tribo/calibrate/speed_curve_fit.hpp"
#include "tribo/common/friction_map.hpp"
#include "tribo/control/estimator.hpp"
#include "tribo/control/observer.hpp"
#include "tribo/plant/config.hpp"
#include "tribo/plant/table_model.hpp"

using namespace tribo;
using namespace tribo::control;

TEST(FrictionMap, TheFlatCurveIsThePapersModelExactly) {
  const SpeedCurve flat;
  EXPECT_TRUE(flat.is_flat());
  for (double v : {0.0, 1e-4, 0.01, 3.0}) EXPECT_EQ(flat.level_n(37.25, v), 37.25);
  const FrictionProfile p(1.0, 0.0, {20.0, 80.0, 35.0});
  const FrictionShape paper = FrictionShape::symmetric(p);
  for (double x : {0.1, 0.45, 0.9}) {
    EXPECT_EQ(paper.at(x, 1.0, 0.2), p.at(x));
    EXPECT_EQ(paper.at(x, -1.0, 0.0), p.at(x));
  }
}

TEST(FrictionMap, TheCurveFallsFromTheLevelToTheSlidingRatioAndAddsViscous) {
  const SpeedCurve c{0.7, 0.02, 10.0};
  EXPECT_FALSE(c.is_flat());
  EXPECT_DOUBLE_EQ(c.level_n(50.0, 0.0), 50.0);
  EXPECT_NEAR(c.level_n(50.0, 0.02), 50.0 * (0.7 + 0.3 / M_E) + 10.0 * 0.02, 1e-12);
  EXPECT_NEAR(c.level_n(50.0, 0.2), 0.7 * 50.0 + 10.0 * 0.2, 1e-12);  // exp(-100): the ratio alone
  // The plant's Coulomb table slides on the same curve (its viscous term in newtons, c = 1 here).
  Params p;
  p.plant.coulomb_ratio = 0.7;
  p.plant.stribeck_velocity_mps = 0.02;
  p.plant.viscous_n_s_per_m = 10.0;
  p.plant.initial_position_m = 0.5;
  validate(p);
  const ProfileSet truth = plant_profile(p.plant);
  plant::TableModel table(p.plant, truth, 0.5);
  table.advance(0.01, 150.0);  // accelerate well past the Stribeck speed (about 1 m/s, 5 mm on)
  const double v = table.velocity_mps();
  ASSERT_GT(v, 0.2);
  const double level = p.plant.c * truth.forward.at(table.position_m());
  const SpeedCurve stribeck{0.7, 0.02, 0.0};
  EXPECT_NEAR(table.friction_force_n(150.0), stribeck.level_n(level, v) + 10.0 * v, 1e-9);
}

// A table sliding with Stribeck and viscous friction, F = c [f_s(x) s(|v|) + b |v|] sgn(v), at a speed that sweeps
// through the Stribeck region: the observer on the map learns c; the paper's shape (flat) on the same data learns
// a blend of the curve instead, wrong at every speed.
TEST(FrictionMap, TheObserverOnTheMapLearnsTheTablesScaleWhereThePapersShapeCannot) {
  const FrictionProfile p(0.1, 0.0, {40.0, 60.0, 50.0, 70.0});
  const SpeedCurve truth_curve{0.6, 0.01, 15.0};
  const double m = 1.0, c = 1.2, dt = 1e-3;
  const ObserverParams op{2.0, 2.0, m, 0.0};
  FrictionObserver map(op, FrictionShape::symmetric(p).along(truth_curve));
  FrictionObserver paper(op, FrictionShape::symmetric(p));
  double x = 0.0, worst_map = 0.0, worst_paper = 0.0;
  for (int i = 0; i <= 8000; ++i) {
    const double t = i * dt;
    const double v = 0.05 * (1.2 + std::sin(2.0 * M_PI * t));  // 10-110 mm/s, forward
    const double a = 0.05 * 2.0 * M_PI * std::cos(2.0 * M_PI * t);
    const double w = m * a + c * truth_curve.level_n(p.at(x), v);  // the force that makes exactly this motion
    map.update(x, v, w, dt);
    paper.update(x, v, w, dt);
    if (t > 4.0) {
      worst_map = std::max(worst_map, std::fabs(map.c_hat() - c));
      worst_paper = std::max(worst_paper, std::fabs(paper.c_hat() - c));
    }
    x += v * dt;
  }
  EXPECT_LT(worst_map, 0.02 * c) << "the map's scale, learnt";
  EXPECT_GT(worst_paper, 0.1 * c) << "the flat shape cannot hold one c over the speed curve";
}

TEST(FrictionMap, AnEstimatorRefusesAMapThatIsNotOne) {
  const ProfileSet profiles = ProfileSet::symmetric(FrictionProfile(1.0, 0.0, {50.0}));
  const std::vector<SpeedCurve> bad_maps{{0.0, 0.01, 0.0}, {1.2, 0.01, 0.0}, {0.8, 0.0, 0.0}, {0.8, 0.01, -1.0},
                                        {0.8, std::nan(""), 0.0}};
  for (const SpeedCurve& bad : bad_maps) {
    EstimatorConfig config;
    config.map = bad;
    EXPECT_THROW(FrictionEstimator(config, Scheme::position, profiles, 400.0), std::invalid_argument);
  }
}

TEST(FrictionFamily, ASeedDrawsTheSameTablesEachWithinTheFamily) {
  const auto a = family::draw(40, 7), b = family::draw(40, 7), other = family::draw(40, 8);
  int rigid = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].sliding_ratio, b[i].sliding_ratio);
    EXPECT_EQ(a[i].presliding_m, b[i].presliding_m);
    EXPECT_EQ(a[i].ballscrew, i % 2 == 1);
    EXPECT_GE(a[i].sliding_ratio, 0.6);
    EXPECT_LE(a[i].sliding_ratio, 1.0);
    EXPECT_GE(a[i].stribeck_speed_mps, 0.005);
    EXPECT_LE(a[i].stribeck_speed_mps, 0.1);
    EXPECT_GE(a[i].viscous_n_s_per_m, 0.0);
    EXPECT_LE(a[i].viscous_n_s_per_m, 20.0);
    if (a[i].presliding_m == 0.0) {
      ++rigid;
    } else {
      EXPECT_GE(a[i].presliding_m, 1e-4);
      EXPECT_LE(a[i].presliding_m, 5e-3);
    }
    // The drawn table is the plant's: its contact's presliding distance is the drawn travel.
    const Params p = family::plant_of(a[i]);
    EXPECT_EQ(p.plant.coulomb_ratio, a[i].sliding_ratio);
    EXPECT_EQ(p.plant.friction_model == plant::FrictionModel::lugre, a[i].presliding_m > 0.0);
    if (a[i].presliding_m > 0.0) {
      EXPECT_NEAR(plant::presliding_distance_m(p.plant), a[i].presliding_m, 1e-12);
    }
  }
  EXPECT_GT(rigid, 0);
  EXPECT_LT(rigid, 40);
  EXPECT_NE(a[0].sliding_ratio, other[0].sliding_ratio);
}

// The family's verdict, offline and deterministic, on the first four tables of seed 1 (one rigid, three with
// presliding, 0.29 to 1.2 mm): tribo's best (the preset with the table's map and contact, true or measured by
// the speed sweep, at the tuned gains) has at most a third of the constant scheme's friction error, and of the
// paper's scheme's, no reversal in any dwell, c^ within 10 % over every dwell and every stroke end within 10 um on
// the ballscrew and 0.1 mm on the paper's table (docs/friction-map.md: all of it on the 20 tables of seeds 1-6).
TEST(FrictionFamily, OnTablesBeyondThePapersModelTribosBestMeetsTheIssuesGoals) {
  const std::string dir = ::testing::TempDir() + "tribo_family";
  testing::internal::CaptureStdout();
  ASSERT_EQ(family::run(4, 1, dir), 0);
  testing::internal::GetCapturedStdout();
  std::ifstream in(dir + "/family.json");
  const auto runs = nlohmann::json::parse(in);
  ASSERT_EQ(runs.size(), 24u);  // four tables, six schemes
  std::map<int, std::map<std::string, nlohmann::json>> by;
  for (const auto& r : runs) {
    by[r["table"].get<int>()][r["scheme"].get<std::string>()] = r;
    EXPECT_TRUE(std::isfinite(r["friction_error_moving_n"].get<double>()));
  }
  int elastic = 0, millimetre = 0;
  for (const auto& [table, schemes] : by) {
    SCOPED_TRACE("table " + std::to_string(table));
    auto error = [&](const char* s) { return schemes.at(s)["friction_error_moving_n"].get<double>(); };
    EXPECT_LT(error("constant"), error("none")) << "any compensation helps";
    const bool ballscrew = schemes.at("none")["ballscrew"].get<bool>();
    const double presliding = schemes.at("none")["presliding_m"].get<double>();
    elastic += presliding > 0.0 ? 1 : 0;
    millimetre += presliding >= 1e-3 ? 1 : 0;
    for (const char* best : {"tribo's best, true map", "tribo's best, measured"}) {
      SCOPED_TRACE(best);
      const auto& r = schemes.at(best);
      EXPECT_LT(3.0 * error(best), error("constant"));
      EXPECT_LT(3.0 * error(best), error("constant, tuned gains")) << "the gains alone are not the gain";
      EXPECT_LT(error(best), error("paper (position)"));
      EXPECT_EQ(r["worst_dwell_reversals"].get<double>(), 0.0);
      EXPECT_LE(r["worst_c_hat_drift"].get<double>(), 0.1);
      EXPECT_LE(r["worst_stroke_end_m"].get<double>(), ballscrew ? 10e-6 : 1e-4);
    }
  }
  EXPECT_EQ(elastic, 3);
  EXPECT_EQ(millimetre, 1) << "the ballscrew table all schemes lost on before the tuned gains";
}

// The speed sweep's analysis: runs at constant speeds over the Stribeck region and beyond give back the curve, each
// figure within a few of its standard errors, and the issue's tolerances (ratio within 0.05, Stribeck speed within
// 25 %, viscous within 10 % or 0.5 N s/m) on data as noisy as a run's mean force (0.3 N).
TEST(SpeedCurveFit, RunsAtConstantSpeedsGiveBackTheCurveWithItsUncertainty) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0.0, 0.3);
  for (const SpeedCurve truth : {SpeedCurve{0.65, 0.008, 12.0}, SpeedCurve{0.9, 0.06, 3.0}, SpeedCurve{1.0, 0.02, 0.0}}) {
    SCOPED_TRACE("r " + std::to_string(truth.sliding_ratio) + ", v_s " + std::to_string(truth.stribeck_speed_mps));
    const double level = 55.0;
    std::vector<calibrate::SpeedPoint> runs;
    for (double v = 0.001; v <= 1.0; v *= 1.35) runs.push_back({v, truth.level_n(level, v) + noise(rng)});
    const calibrate::SpeedCurveFit fit = calibrate::fit_speed_curve(runs);
    EXPECT_NEAR(fit.curve.sliding_ratio, truth.sliding_ratio, 0.05);
    EXPECT_NEAR(fit.curve.viscous_n_s_per_m, truth.viscous_n_s_per_m, std::max(0.5, 0.1 * truth.viscous_n_s_per_m));
    EXPECT_NEAR(fit.level_n, level, 1.0);
    EXPECT_LT(fit.rms_residual_n, 0.6);
    EXPECT_LE(std::fabs(fit.curve.sliding_ratio - truth.sliding_ratio), 5.0 * fit.sliding_ratio_se + 1e-3);
    EXPECT_LE(std::fabs(fit.curve.viscous_n_s_per_m - truth.viscous_n_s_per_m), 5.0 * fit.viscous_se_n_s_per_m + 1e-3);
    if (truth.sliding_ratio < 1.0) {  // without a dip there is no Stribeck speed to find
      EXPECT_NEAR(fit.curve.stribeck_speed_mps, truth.stribeck_speed_mps, 0.25 * truth.stribeck_speed_mps);
      EXPECT_GT(fit.stribeck_speed_se_mps, 0.0);
      EXPECT_EQ(fit.stribeck_at_edge, 0) << "inside the runs' speeds: a value";
    }
  }
}

// Where every run that slid steadily lies above the dip (the paper's 1 kg table sticks and slips below 20-30 mm/s),
// the Stribeck speed the fit gives sits on the lower edge of its search, half the slowest run: a bound, which the fit
// says, not a value; r and b are then the runs' line's.
TEST(SpeedCurveFit, ADipBelowTheSlowestRunIsABoundNotAValue) {
  const SpeedCurve truth{0.65, 0.0075, 9.0};
  std::vector<calibrate::SpeedPoint> runs;
  for (double v = 0.03; v <= 0.3; v *= 1.5) runs.push_back({v, truth.level_n(52.0, v)});
  const calibrate::SpeedCurveFit fit = calibrate::fit_speed_curve(runs, 52.0);
  EXPECT_EQ(fit.stribeck_at_edge, -1);
  EXPECT_NEAR(fit.curve.stribeck_speed_mps, 0.015, 0.015 * 0.02) << "half the slowest run";
  EXPECT_GT(fit.curve.stribeck_speed_mps, truth.stribeck_speed_mps) << "the bound is above the truth";
  // The runs see none of the dip: r and b from their line, not with the tail of a dip at the bound standing in.
  EXPECT_NEAR(fit.curve.sliding_ratio, truth.sliding_ratio, 0.002);
  EXPECT_NEAR(fit.curve.viscous_n_s_per_m, truth.viscous_n_s_per_m, 0.05);
}

// Runs read to a few millinewtons above a dip they cannot see (seed 1's paper table 0: steady from 31 mm/s, its dip
// at 7.5) show a curvature of their own, here 0.01 N: under 1 % of the level that is no dip of the runs, and the
// profile's level anchors the fit (r 0.65), where a dip of r 0.9995 at 0.1 m/s would have passed its two standard
// errors and stood for the runs' own (r 1.00).
TEST(SpeedCurveFit, ACurvatureOfMillinewtonsIsNoDipOfTheRuns) {
  const SpeedCurve truth{0.65, 0.0075, 9.0};
  std::vector<calibrate::SpeedPoint> runs;
  for (double v = 0.031; v <= 0.31; v *= 1.58) {
    runs.push_back({v, truth.level_n(52.0, v) + 0.01 * std::exp(-(v / 0.1) * (v / 0.1))});
  }
  const calibrate::SpeedCurveFit fit = calibrate::fit_speed_curve(runs, 52.0);
  EXPECT_NEAR(fit.curve.sliding_ratio, truth.sliding_ratio, 0.05);
  EXPECT_NEAR(fit.level_n, 52.0, 1e-9) << "the profile's level";
}

// Runs that slide above the profile's level show no dip below them: that level is not theirs, and their own fit
// stands (the paper's LuGre table: a staircase profile 17 % off under flat runs). Anchored, b took the difference
// (10 N s/m for 0). A direction without a dip gives the map no Stribeck speed: the other direction's stands.
TEST(SpeedCurveFit, RunsAboveTheProfilesLevelKeepTheirOwnLevel) {
  std::vector<calibrate::SpeedPoint> flat;
  for (double v = 0.002; v <= 0.31; v *= 1.58) flat.push_back({v, 51.34});
  const calibrate::SpeedCurveFit own = calibrate::fit_speed_curve(flat, 49.5);
  EXPECT_EQ(own.curve.sliding_ratio, 1.0);
  EXPECT_NEAR(own.curve.viscous_n_s_per_m, 0.0, 0.05);
  EXPECT_NEAR(own.level_n, 51.34, 0.01);
  std::vector<calibrate::SpeedPoint> dip;
  for (double v = 0.002; v <= 0.31; v *= 1.58) dip.push_back({v, SpeedCurve{0.8, 0.02, 2.0}.level_n(52.0, v)});
  const SpeedCurve map = calibrate::mean_of_directions(own, calibrate::fit_speed_curve(dip, 52.0));
  EXPECT_NEAR(map.stribeck_speed_mps, 0.02, 2e-4) << "the direction with the dip, not a mean with a default";
  EXPECT_NEAR(map.sliding_ratio, 0.9, 1e-3);
}

TEST(SpeedCurveFit, TooFewOrBadRunsAreRefusedWithWhatToFix) {
  const std::vector<calibrate::SpeedPoint> four{{0.01, 50}, {0.02, 45}, {0.04, 42}, {0.08, 41}};
  EXPECT_THROW(calibrate::fit_speed_curve(four), std::invalid_argument);
  auto bad = four;
  bad.push_back({-0.1, 40});
  EXPECT_THROW(calibrate::fit_speed_curve(bad), std::invalid_argument);
  bad.back() = {0.16, std::nan("")};
  EXPECT_THROW(calibrate::fit_speed_curve(bad), std::invalid_argument);
  // Friction that rises with speed towards a lower level at rest is no Stribeck curve of a positive level.
  const std::vector<calibrate::SpeedPoint> negative{{0.01, -5}, {0.02, -4}, {0.04, -6}, {0.08, -5}, {0.16, -5}};
  EXPECT_THROW(calibrate::fit_speed_curve(negative), std::invalid_argument);
}
