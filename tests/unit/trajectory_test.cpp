// Trajectories for more than one axis (issue 15): the square wave, the sine, the ISO 230-4 circle and a machine's
// point-to-point move (issue 28), the PD
// law's feedforward of a moving reference, and the compensation's direction at rest.
#include <gtest/gtest.h>

#include <cmath>

#include "tribo/params/params.hpp"
#include "tribo/control/axis_controller.hpp"
#include "tribo/control/trajectory.hpp"

using namespace tribo;
using namespace tribo::control;

namespace {
constexpr double kPi = 3.14159265358979323846;

Trajectory circle() {
  Trajectory t;
  t.shape = Shape::circle;
  t.levels = SquareWave{0.1, 0.2, 4.0};
  t.radius_m = 0.05;
  t.feed_mps = 0.04;
  t.lead_in_s = 1.0;
  return t;
}

// x_d' and x_d'' are the derivatives of x_d: central differences of the position and the velocity.
void expect_derivatives(const Trajectory& t, double t_s, unsigned axis) {
  const double h = 1e-5;
  const Setpoint s = t.at(t_s, axis), a = t.at(t_s - h, axis), b = t.at(t_s + h, axis);
  EXPECT_NEAR(s.velocity_mps, (b.position_m - a.position_m) / (2 * h), 1e-6) << "t " << t_s << ", axis " << axis;
  EXPECT_NEAR(s.acceleration_mps2, (b.velocity_mps - a.velocity_mps) / (2 * h), 1e-5) << "t " << t_s << ", axis " << axis;
}
}  // namespace

TEST(Trajectory, TheSquareWaveIsThePapersWithoutFeedforward) {
  Trajectory t;
  t.levels = SquareWave{0.0, 1.1, 4.0};
  for (double s : {0.0, 1.0, 2.5, 3.99, 6.0}) {
    const Setpoint p = t.at(s, 0);
    EXPECT_EQ(p.position_m, t.levels.at(s));
    EXPECT_EQ(p.velocity_mps, 0.0);
    EXPECT_EQ(p.acceleration_mps2, 0.0);
  }
  EXPECT_EQ(t.at(1.0, 0).position_m, 1.1);
  EXPECT_EQ(t.at(3.0, 0).position_m, 0.0);
}

TEST(Trajectory, TheSineStartsAtRestAtLowReachesHighAtHalfAPeriodAndHasItsDerivatives) {
  Trajectory t;
  t.shape = Shape::sine;
  t.levels = SquareWave{0.1, 0.11, 4.0};
  EXPECT_EQ(t.at(-1.0, 0).position_m, 0.1);
  EXPECT_NEAR(t.at(0.0, 0).position_m, 0.1, 1e-15);
  EXPECT_NEAR(t.at(0.0, 0).velocity_mps, 0.0, 1e-15);
  EXPECT_NEAR(t.at(2.0, 0).position_m, 0.11, 1e-12);
  for (double s : {0.3, 1.0, 2.7, 5.1}) expect_derivatives(t, s, 0);
}

TEST(Trajectory, AMoveGoesOutAndBackInTrapezoidsAtItsSpeedAndAccelerationAndDwells) {
  Trajectory t;
  t.shape = Shape::move;
  t.levels = SquareWave{0.1, 0.11, 4.0};
  t.move_speed_mps = 0.02;
  t.move_accel_mps2 = 0.5;
  // 10 mm: 40 ms up to 20 mm/s (0.4 mm), 0.46 s cruising, 40 ms down: 0.54 s.
  EXPECT_NEAR(t.move_s(), 0.54, 1e-12);
  EXPECT_EQ(t.at(-1.0, 0).position_m, 0.1);
  EXPECT_NEAR(t.at(0.02, 0).acceleration_mps2, 0.5, 1e-12);
  EXPECT_NEAR(t.at(0.3, 0).velocity_mps, 0.02, 1e-12);
  EXPECT_NEAR(t.at(0.3, 0).acceleration_mps2, 0.0, 1e-12);
  for (double s : {0.54, 1.0, 1.99}) {
    EXPECT_NEAR(t.at(s, 0).position_m, 0.11, 1e-12) << s;
    EXPECT_EQ(t.at(s, 0).velocity_mps, 0.0) << s;
  }
  EXPECT_NEAR(t.at(2.3, 0).velocity_mps, -0.02, 1e-12) << "and back";
  EXPECT_NEAR(t.at(2.6, 0).position_m, 0.1, 1e-12);
  for (double s : {0.01, 0.2, 0.52, 2.03, 2.33, 2.53, 4.1}) expect_derivatives(t, s, 0);
  t.move_speed_mps = 1.0;  // never reached on 10 mm at 0.5 m/s^2: a triangle of 2 sqrt(d / a)
  EXPECT_NEAR(t.move_s(), 2.0 * std::sqrt(0.01 / 0.5), 1e-12);
  EXPECT_NEAR(t.at(0.5 * t.move_s(), 0).position_m, 0.105, 1e-12);
}

TEST(Trajectory, AMoveThatCannotEndWithinHalfAPeriodIsRefusedWithWhatToRaise) {
  Params p;
  p.reference.shape = Shape::move;
  p.reference.levels = SquareWave{0.0, 1.0, 4.0};
  p.reference.move_speed_mps = 0.1;  // 1 m at 0.1 m/s: over 10 s
  try {
    validate(p);
    FAIL() << "a move longer than half a period was taken";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("reference.move"), std::string::npos) << e.what();
  }
}

TEST(Trajectory, TheCircleStartsAtRestAtLowLowAndRunsAtTheFeedOnItsRadiusAfterTheLeadIn) {
  const Trajectory t = circle();
  for (unsigned axis : {0u, 1u}) {
    EXPECT_NEAR(t.at(0.0, axis).position_m, 0.1, 1e-15) << axis;
    EXPECT_EQ(t.at(0.0, axis).velocity_mps, 0.0) << axis;
    EXPECT_NEAR(t.at(-2.0, axis).position_m, 0.1, 1e-15) << "before the start: where it starts";
  }
  for (double s : {0.2, 0.7, 1.3, 4.0, 9.0}) {
    expect_derivatives(t, s, 0);
    expect_derivatives(t, s, 1);
    expect_derivatives(t, s, 2);  // axes 2 and 3: the X and Y of a second circle, the same
    const Setpoint x = t.at(s, 0), y = t.at(s, 1);
    EXPECT_NEAR(std::hypot(x.position_m - 0.15, y.position_m - 0.1), 0.05, 1e-12) << "on the circle at " << s;
    EXPECT_EQ(t.at(s, 2).position_m, x.position_m);
    EXPECT_EQ(t.at(s, 3).position_m, y.position_m);
    if (s > t.lead_in_s) {
      EXPECT_NEAR(std::hypot(x.velocity_mps, y.velocity_mps), 0.04, 1e-12) << "at the feed at " << s;
    } else {
      EXPECT_LT(std::hypot(x.velocity_mps, y.velocity_mps), 0.04) << "ramping up at " << s;
    }
  }
  // Counter-clockwise from 180 deg: Y goes down first; X reverses at 360 deg, where theta = 2 pi.
  EXPECT_LT(t.at(0.5, 1).velocity_mps, 0.0);
  const double t_360 = 0.5 * t.lead_in_s + kPi * t.radius_m / t.feed_mps;
  EXPECT_NEAR(t.circle_angle(t_360), 2 * kPi, 1e-12);
  EXPECT_NEAR(t.at(t_360, 0).velocity_mps, 0.0, 1e-12);
  EXPECT_NEAR(t.at(t_360, 0).position_m, 0.2, 1e-12);
  EXPECT_NEAR(t.revolution_s(), 2 * kPi * 0.05 / 0.04, 1e-12);
}

TEST(Trajectory, ParametersBuildItAndRefuseACircleBeyondTheTravel) {
  Params p;
  set_param("reference.shape=circle", p);
  set_param("reference.low_m=0.3", p);
  set_param("reference.radius_m=0.2", p);
  validate(p);  // X in [0.3, 0.7], Y in [0.1, 0.5]: inside the paper table's travel (-0.3 .. 1.4 m)
  const Trajectory& t = p.reference;
  EXPECT_EQ(t.shape, Shape::circle);
  EXPECT_EQ(t.radius_m, 0.2);
  set_param("reference.low_m=-0.1", p);  // Y would go to -0.3, beyond the soft limit -0.2
  try {
    validate(p);
    FAIL() << "a circle below the travel passed";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("the circle's lowest Y"), std::string::npos) << e.what();
  }
  EXPECT_THROW(set_param("reference.shape=ellipse", p), std::invalid_argument);
}

TEST(PdFeedforward, AnAxisOnAMovingReferenceGetsItsMassTimesTheAccelerationAndNoDampingOfTheReferenceSpeed) {
  AxisConfig c;
  c.scheme = Scheme::none;
  c.gains = PdGains{1000.0, 50.0};
  c.estimator.observer.mass_kg = 20.0;
  c.output.force_limit_n = 400.0;
  AxisController ctl(c, ProfileSet{});
  CycleInput in{1, 1'000'000, 0.2, 0.03, 0.0, 0.2, 0.03, 0.5};  // on the reference, at its speed
  CycleOutput out = ctl.step(in);
  EXPECT_NEAR(out.pd_force_n, 20.0 * 0.5, 1e-12);
  EXPECT_NEAR(out.command_n, 10.0, 1e-12);
  in = CycleInput{2, 2'000'000, 0.199, 0.02, 0.0, 0.2, 0.03, 0.0};  // 1 mm and 10 mm/s behind
  out = ctl.step(in);
  EXPECT_NEAR(out.pd_force_n, 1000.0 * 0.001 + 50.0 * 0.01, 1e-9);
}

namespace {
// One cycle of the position scheme with the table at rest while the reference moves at x_d' (after a primed one).
CycleOutput at_rest_with_reference_moving(bool follow, double setpoint_velocity_mps) {
  AxisConfig c;
  c.scheme = Scheme::position;
  c.gains = PdGains{0.0, 0.0};
  c.estimator.observer.c_hat_initial = 0.5;
  c.lookup.rest_direction = follow ? RestDirection::reference : RestDirection::velocity;
  const ProfileSet profile{FrictionProfile(1.0, 0.0, std::vector<double>(10, 40.0)),
                           FrictionProfile(1.0, 0.0, std::vector<double>(10, 40.0)), false};
  AxisController ctl(c, profile);
  ctl.step(CycleInput{1, 1'000'000, 0.3, 0.0, 0.0, 0.3, setpoint_velocity_mps, 0.0});
  return ctl.step(CycleInput{2, 2'000'000, 0.3, 0.0, 0.0, 0.3, setpoint_velocity_mps, 0.0});
}
}  // namespace

TEST(RestDirection, AtRestTheCompensationPushesTheWayTheReferenceMovesOnlyWhenAskedAndOnlyIfItMoves) {
  EXPECT_EQ(at_rest_with_reference_moving(false, 0.01).compensation_n, 0.0) << "the paper's: sgn(0) = 0";
  EXPECT_NEAR(at_rest_with_reference_moving(true, 0.01).compensation_n, 0.5 * 40.0, 1e-12);
  EXPECT_NEAR(at_rest_with_reference_moving(true, -0.01).compensation_n, -0.5 * 40.0, 1e-12);
  EXPECT_EQ(at_rest_with_reference_moving(true, 0.0).compensation_n, 0.0) << "a still reference (the square wave)";
  Params p;
  EXPECT_EQ(p.controller.axis.lookup.rest_direction, RestDirection::velocity) << "the default is the paper's";
  set_param("controller.rest_direction=reference", p);
  EXPECT_EQ(p.controller.axis.lookup.rest_direction, RestDirection::reference);
}

TEST(RestDirection, TheLeadMovesThePdsSetpointByTheCompensationOverTheStiffness) {
  AxisConfig c;
  c.scheme = Scheme::position;
  c.gains = PdGains{1000.0, 0.0};
  c.estimator.observer.c_hat_initial = 0.5;
  c.lookup.rest_direction = RestDirection::feedforward;
  c.compensation.lead_stiffness_n_per_m = 1e6;
  const ProfileSet profile{FrictionProfile(1.0, 0.0, std::vector<double>(10, 40.0)),
                           FrictionProfile(1.0, 0.0, std::vector<double>(10, 40.0)), false};
  AxisController ctl(c, profile);
  ctl.step(CycleInput{1, 1'000'000, 0.3, 0.0, 0.0, 0.3, 0.01, 0.0});
  const CycleOutput out = ctl.step(CycleInput{2, 2'000'000, 0.3, 0.0, 0.0, 0.3, 0.01, 0.0});
  EXPECT_NEAR(out.compensation_n, 0.5 * 40.0, 1e-12) << "at rest, the reference moving: its direction";
  EXPECT_NEAR(out.pd_force_n, 1000.0 * 20.0 / 1e6, 1e-12) << "Kp times the wind-up the setpoint leads by";
  // The table's inertia too: a 12 kg table accelerated at 2 m/s^2 winds the screw by 24 N more.
  c.compensation.lead_mass_kg = 12.0;
  AxisController accelerating(c, profile);
  accelerating.step(CycleInput{1, 1'000'000, 0.3, 0.0, 0.0, 0.3, 0.01, 2.0});
  const CycleOutput a = accelerating.step(CycleInput{2, 2'000'000, 0.3, 0.0, 0.0, 0.3, 0.01, 2.0});
  EXPECT_NEAR(a.pd_force_n, 1000.0 * (20.0 + 12.0 * 2.0) / 1e6 + c.estimator.observer.mass_kg * 2.0, 1e-12)
      << "Kp (F^ + m x_d'') / k, beside the m^ x_d'' feedforward";
}

// The feedforward's speed along the friction map is the encoder's, inside the velocity deadband too: with the
// deadband's zero the map read the breakaway at 1 mm/s and 9 % less one count above, a step inside the Stribeck
// dip at every quadrant (G on the two-mass circle from scratch 13.4 against 9.9 um without it, docs/circle.md).
TEST(RestDirection, TheFeedforwardReadsTheMapAtTheMeasuredSpeedInsideTheDeadbandToo) {
  AxisConfig c;
  c.scheme = Scheme::position;
  c.gains = PdGains{0.0, 0.0};
  c.estimator.observer.c_hat_initial = 1.0;
  c.estimator.map.sliding_ratio = 0.8;
  c.estimator.map.stribeck_speed_mps = 0.002;
  c.velocity_deadband_mps = 0.0011;
  c.lookup.rest_direction = RestDirection::feedforward;
  const ProfileSet profile{FrictionProfile(1.0, 0.0, std::vector<double>(10, 50.0)),
                           FrictionProfile(1.0, 0.0, std::vector<double>(10, 50.0)), false};
  auto compensation_at = [&](double v_mps) {
    AxisController ctl(c, profile);
    ctl.step(CycleInput{1, 1'000'000, 0.3, v_mps, 0.0, 0.3, 0.002, 0.0});
    return ctl.step(CycleInput{2, 2'000'000, 0.3, v_mps, 0.0, 0.3, 0.002, 0.0}).compensation_n;
  };
  const double q = 0.001 / 0.002;
  EXPECT_NEAR(compensation_at(0.001), 50.0 * (0.8 + 0.2 * std::exp(-q * q)), 1e-9) << "1 mm/s, inside the deadband";
  EXPECT_NEAR(compensation_at(0.0), 50.0, 1e-9) << "at rest: the breakaway";
  EXPECT_NEAR(compensation_at(-0.001), compensation_at(0.001), 1e-12) << "the sign is the reference's";
}

TEST(RestDirection, ANonFiniteReferenceSpeedOrAccelerationIsRefusedWithZeroForce) {
  AxisConfig c;
  c.scheme = Scheme::none;
  AxisController ctl(c, ProfileSet{});
  for (double bad : {std::nan(""), HUGE_VAL}) {
    const CycleOutput a = ctl.step(CycleInput{1, 1'000'000, 0.0, 0.0, 0.0, 0.1, bad, 0.0});
    const CycleOutput b = ctl.step(CycleInput{2, 2'000'000, 0.0, 0.0, 0.0, 0.1, 0.0, bad});
    EXPECT_FALSE(a.input_valid);
    EXPECT_FALSE(b.input_valid);
    EXPECT_EQ(a.command_n, 0.0);
    EXPECT_EQ(b.command_n, 0.0);
  }
}
