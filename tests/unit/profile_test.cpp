#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

#include "tribo/common/profile.hpp"

using tribo::FrictionProfile;
using tribo::ProfileSet;

namespace {
std::string error_of(const std::string& text) {
  std::istringstream in(text);
  try {
    tribo::parse_profile_csv(in, "p.csv");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(PaperProfile, HasOneHundredSegmentsDrawnInThirtyToEightyNewtonsFromTheSeed) {
  const ProfileSet a = tribo::paper_profile(7);
  const ProfileSet b = tribo::paper_profile(7);
  const ProfileSet c = tribo::paper_profile(8);
  ASSERT_EQ(a.forward.values_n().size(), 100u);
  EXPECT_DOUBLE_EQ(a.forward.period_m(), 1.0);
  EXPECT_EQ(a.forward.values_n(), b.forward.values_n());
  EXPECT_NE(a.forward.values_n(), c.forward.values_n());
  double lo = 1e9, hi = -1e9;
  for (double v : a.forward.values_n()) {
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  EXPECT_GE(lo, 30.0);
  EXPECT_LT(hi, 80.0);
  EXPECT_GT(hi - lo, 35.0) << "100 uniform draws should spread over most of the range";
  EXPECT_FALSE(a.asymmetric);
}

TEST(FrictionProfileLookup, RepeatsEveryPeriodAndHandlesNegativePositions) {
  const FrictionProfile p(1.0, 0.0, {10.0, 20.0, 30.0, 40.0});
  EXPECT_DOUBLE_EQ(p.at(0.0), 10.0);
  EXPECT_DOUBLE_EQ(p.at(0.26), 20.0);
  EXPECT_DOUBLE_EQ(p.at(0.99), 40.0);
  EXPECT_DOUBLE_EQ(p.at(1.26), 20.0);
  EXPECT_DOUBLE_EQ(p.at(-0.01), 40.0);
  EXPECT_DOUBLE_EQ(p.at(-1.74), 20.0);
  EXPECT_DOUBLE_EQ(p.mean_n(), 25.0);
}

TEST(FrictionProfileLookup, RefusesNonPositiveOrNonFiniteValues) {
  EXPECT_THROW(FrictionProfile(1.0, 0.0, {1.0, 0.0}), std::invalid_argument);
  EXPECT_THROW(FrictionProfile(1.0, 0.0, {1.0, NAN}), std::invalid_argument);
  EXPECT_THROW(FrictionProfile(0.0, 0.0, {1.0}), std::invalid_argument);
  EXPECT_THROW(FrictionProfile(1.0, 0.0, {}), std::invalid_argument);
}

TEST(ProfileCsv, RoundTripsSymmetricAndAsymmetricProfiles) {
  const ProfileSet sym = tribo::paper_profile(3, 10, 0.005);
  std::stringstream s1;
  tribo::write_profile_csv(s1, sym);
  const ProfileSet back = tribo::parse_profile_csv(s1, "sym.csv");
  EXPECT_FALSE(back.asymmetric);
  EXPECT_NEAR(back.forward.period_m(), 0.005, 1e-15);
  ASSERT_EQ(back.forward.values_n().size(), 10u);
  for (std::size_t i = 0; i < 10; ++i) EXPECT_NEAR(back.forward.values_n()[i], sym.forward.values_n()[i], 1e-9);

  const ProfileSet asym{FrictionProfile(2.0, 0.5, {1, 2}), FrictionProfile(2.0, 0.5, {3, 4}), true};
  std::stringstream s2;
  tribo::write_profile_csv(s2, asym);
  const ProfileSet back2 = tribo::parse_profile_csv(s2, "asym.csv");
  EXPECT_TRUE(back2.asymmetric);
  EXPECT_DOUBLE_EQ(back2.forward.origin_m(), 0.5);
  EXPECT_DOUBLE_EQ(back2.backward.values_n()[1], 4.0);
  EXPECT_DOUBLE_EQ(back2.at(1.6, -1.0), 4.0);
  EXPECT_DOUBLE_EQ(back2.at(1.6, +1.0), 2.0);
}

TEST(ProfileCsv, WithoutHeaderThePeriodIsTheSpanOfTheRows) {
  std::istringstream in("x_m,forward_n\n0.0,5\n0.25,6\n0.5,7\n0.75,8\n");
  const ProfileSet p = tribo::parse_profile_csv(in, "p.csv");
  EXPECT_DOUBLE_EQ(p.forward.period_m(), 1.0);
}

TEST(ProfileCsv, RefusesBadFilesNamingTheLine) {
  EXPECT_NE(error_of("x_m,forward_n\n0,5\n0.5,-1\n").find("p.csv:3: forward_n must be a positive"), std::string::npos);
  EXPECT_NE(error_of("x_m,forward_n\n0,5\n0.5,nan\n").find("p.csv:3"), std::string::npos);
  EXPECT_NE(error_of("x_m,forward_n\n0,5\n0.5,abc\n").find("p.csv:3: forward_n is not a number"), std::string::npos);
  EXPECT_NE(error_of("x_m,forward_n\n0,5\n0.5,6\n1.2,7\n").find("p.csv:4: x_m = 1.2"), std::string::npos);
  EXPECT_NE(error_of("# period_m: 2.0\nx_m,forward_n\n0,5\n0.5,6\n").find("p.csv:4"), std::string::npos);
  EXPECT_NE(error_of("x_m,forward_n,backward_n\n0,5,6\n0.5,6\n").find("p.csv:3: expected 3 columns"),
            std::string::npos);
  EXPECT_NE(error_of("position,force\n0,5\n").find("p.csv:1: expected the column header"), std::string::npos);
  EXPECT_NE(error_of("x_m,forward_n\n").find("no segment rows"), std::string::npos);
  EXPECT_NE(error_of("x_m,forward_n\n0,5\n0,6\n").find("p.csv:3: x_m must increase"), std::string::npos);
  EXPECT_EQ(error_of("# period_m: 1.0\nx_m,forward_n\n0,5\n0.5,6\n"), "");
}

TEST(BallscrewProfile, RepeatsWithThePitchDiffersByDirectionAndStaysNearItsLevel) {
  tribo::BallscrewProfileSpec spec;
  const ProfileSet p = tribo::ballscrew_profile(spec);
  ASSERT_TRUE(p.asymmetric);
  EXPECT_DOUBLE_EQ(p.forward.period_m(), 0.005);
  EXPECT_EQ(p.forward.values_n().size(), 500u);
  EXPECT_NEAR(p.forward.mean_n(), 60.0, 1e-6) << "the harmonics average out over a pitch";
  EXPECT_NEAR(p.backward.mean_n(), 52.0, 1e-6);
  double lo = 1e9, hi = 0.0, diff = 0.0;
  for (std::size_t i = 0; i < 500; ++i) {
    lo = std::min(lo, p.forward.values_n()[i]);
    hi = std::max(hi, p.forward.values_n()[i]);
    diff += std::fabs(p.forward.values_n()[i] / 60.0 - p.backward.values_n()[i] / 52.0);
  }
  EXPECT_GT(hi - lo, 0.2 * 60.0) << "a ripple of tens of percent";
  EXPECT_GT(lo, 0.7 * 60.0);
  EXPECT_GT(diff / 500.0, 0.01) << "backward is shaped differently, not only scaled";
  EXPECT_EQ(p.forward.at(0.0012), p.forward.at(0.0012 + 3 * 0.005));
  spec.seed = 2;
  EXPECT_NE(tribo::ballscrew_profile(spec).forward.values_n(), p.forward.values_n());
}
