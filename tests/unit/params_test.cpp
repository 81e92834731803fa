#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "tribo/params/params.hpp"

namespace {
std::string write_temp(const std::string& text) {
  char name[] = "/tmp/tribo_params_XXXXXX";
  const int fd = mkstemp(name);
  close(fd);
  std::ofstream(name) << text;
  return name;
}
}  // namespace

TEST(Params, DefaultsAreThePapersAndValidate) {
  tribo::Params p;
  EXPECT_DOUBLE_EQ(p.controller.axis.gains.kp_n_per_m, 200.0);
  EXPECT_DOUBLE_EQ(p.controller.axis.gains.kd_n_s_per_m, 20.0);
  EXPECT_DOUBLE_EQ(p.controller.axis.estimator.observer.k, 1.0);
  EXPECT_DOUBLE_EQ(p.controller.axis.estimator.observer.mu, 2.0);
  EXPECT_DOUBLE_EQ(p.reference.levels.high_m, 1.1);
  EXPECT_NO_THROW(tribo::validate(p));
}

TEST(Params, YamlFileOverlaysNestedKeys) {
  const std::string path = write_temp("plant:\n  mass_kg: 2.5\n  seed: 42\ncontroller:\n  scheme: constant\n");
  tribo::Params p;
  tribo::load_params_yaml(path, p);
  EXPECT_DOUBLE_EQ(p.plant.mass_kg, 2.5);
  EXPECT_EQ(p.plant.seed, 42u);
  EXPECT_EQ(p.controller.axis.scheme, tribo::Scheme::constant);
  std::remove(path.c_str());
}

TEST(Params, UnknownKeysAndOutOfRangeValuesAreRefusedByName) {
  tribo::Params p;
  const std::string path = write_temp("plant:\n  mas_kg: 2.5\n");
  try {
    tribo::load_params_yaml(path, p);
    FAIL() << "accepted an unknown key";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("unknown parameter 'plant.mas_kg'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(":2:"), std::string::npos) << "names the line: " << e.what();
    EXPECT_NE(std::string(e.what()).find("did you mean plant.mass_kg"), std::string::npos)
        << "the nearest key first: " << e.what();
    EXPECT_EQ(std::string(e.what()).find("controller.kp_n_per_m"), std::string::npos)
        << "a few nearest keys, not all of them: " << e.what();
  }
  std::remove(path.c_str());
  EXPECT_THROW(tribo::set_param("controller.mu=0.5", p), std::invalid_argument);
  EXPECT_THROW(tribo::set_param("controller.scheme=magic", p), std::invalid_argument);
  EXPECT_THROW(tribo::set_param("controller.kp_n_per_m=abc", p), std::invalid_argument);
  EXPECT_THROW(tribo::set_param("controller.kp_n_per_m=inf", p), std::invalid_argument);
  EXPECT_THROW(tribo::set_param("rt.plant_priority=1.5", p), std::invalid_argument);
  EXPECT_THROW(tribo::set_param("noequals", p), std::invalid_argument);
  tribo::set_param("controller.kp_n_per_m=300", p);
  EXPECT_DOUBLE_EQ(p.controller.axis.gains.kp_n_per_m, 300.0);
}

TEST(Params, CrossFieldRulesAreChecked) {
  tribo::Params p;
  p.controller.axis.output.force_limit_n = 2000.0;  // above the plant's 1000 N
  EXPECT_THROW(tribo::validate(p), std::invalid_argument);
}

TEST(Params, ASetpointBeyondTheEndStopsIsRefusedWithTheStops) {
  tribo::Params p;
  p.plant.travel_min_m = 0.0;
  p.plant.travel_max_m = 0.3;
  p.reference.levels.low_m = 0.1;
  p.reference.levels.high_m = 0.35;
  try {
    tribo::validate(p);
    ADD_FAILURE() << "a setpoint 50 mm past the end stop was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("reference.high_m = 0.350000 m is a setpoint beyond the end stops"),
              std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find("reference.low_m"), std::string::npos) << e.what();
  }
  p.reference.levels.high_m = 0.3;  // on the stop is allowed
  EXPECT_NO_THROW(tribo::validate(p));
}

TEST(Params, YamlDumpReadsBackToTheSameValues) {
  tribo::Params p;
  tribo::set_param("plant.c=1.7", p);
  tribo::set_param("controller.scheme=asymmetric", p);
  const std::string path = write_temp(tribo::params_to_yaml(p));
  tribo::Params q;
  tribo::load_params_yaml(path, q);
  EXPECT_DOUBLE_EQ(q.plant.c, 1.7);
  EXPECT_EQ(q.controller.axis.scheme, tribo::Scheme::asymmetric);
  std::remove(path.c_str());
}

TEST(Params, AKeyThatIsNotAPlainNameIsRefusedWithItsLine) {
  // Found by the configuration fuzzer (scripts/fuzz): a YAML complex key escaped as an uncaught exception.
  tribo::Params p;
  try {
    tribo::parse_params_yaml("plant:\n ? mass_kg: 41.0\n", "cfg.yaml", p);
    FAIL() << "accepted a complex key";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("cfg.yaml:2: a key must be a plain parameter name"), std::string::npos)
        << e.what();
  }
}

TEST(Params, AnIntegerWrittenWithAnExponentIsTheWholeValueNotItsPrefix) {
  tribo::Params p;
  tribo::set_param("plant.seed=1e3", p);
  EXPECT_EQ(p.plant.seed, 1000u);
  tribo::set_param("plant.seed=18000000000000000001", p);  // beyond 2^53: parsed exactly
  EXPECT_EQ(p.plant.seed, 18000000000000000001ull);
  tribo::set_param("run.axes=4e0", p);
  EXPECT_EQ(p.run.axes, 4);
  EXPECT_THROW(tribo::set_param("plant.seed=1.5e0", p), std::invalid_argument);
  EXPECT_THROW(tribo::set_param("plant.seed=-1", p), std::invalid_argument);
}

TEST(Params, AKeyGivenTwiceInAYamlFileIsRefusedWithBothLines) {
  tribo::Params p;
  try {
    tribo::parse_params_yaml("controller:\n  kp_n_per_m: 100\n  k: 2\n  kp_n_per_m: 300\n", "twice.yaml", p);
    FAIL() << "a duplicated key was accepted";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("'controller.kp_n_per_m' is given twice (lines 2 and 4)"), std::string::npos) << what;
  }
  EXPECT_THROW(tribo::parse_params_yaml("plant:\n  c: 1\nplant:\n  seed: 2\n", "sections.yaml", p),
               std::invalid_argument);
}

TEST(Params, TheEnvelopeMustHoldTheReference) {
  tribo::Params p;
  p.controller.envelope.following_error_m = 1.0;  // the paper's step is 1.1 m
  try {
    tribo::validate(p);
    FAIL() << "a following-error limit below the step was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("controller.following_error_m"), std::string::npos) << e.what();
  }
  p = tribo::Params{};
  p.controller.envelope.travel_max_m = 1.0;  // the setpoint 1.1 m lies beyond
  EXPECT_THROW(tribo::validate(p), std::invalid_argument);
  p = tribo::Params{};
  EXPECT_NE(p.run.domain_id, 0) << "domain 0 is every ROS 2 system's default";
}

// Issue 26: a choice is an enum past the parser. Every choice of the registry takes each of its names, and the
// recorded YAML gives that name back (a name the enum does not list is refused with the choices).
TEST(Params, EveryChoiceTakesEachOfItsNamesAndRecordsThatName) {
  int choices = 0;
  for (const tribo::param::Spec& spec : tribo::registry().specs()) {
    if (spec.choices.empty()) continue;
    ++choices;
    std::stringstream names(spec.choices);
    for (std::string name; std::getline(names, name, '|');) {
      tribo::Params p;
      tribo::set_param(spec.key + "=" + name, p);
      const std::string yaml = tribo::params_to_yaml(p);
      const std::string line = spec.key.substr(spec.key.find('.') + 1) + ": \"" + name + "\"";
      EXPECT_NE(yaml.find(line), std::string::npos) << spec.key << " set to " << name;
      tribo::Params q;
      tribo::parse_params_yaml(yaml, "recorded.yaml", q);
      EXPECT_EQ(tribo::params_to_yaml(q), yaml) << spec.key << " " << name;
    }
    tribo::Params p;
    try {
      tribo::set_param(spec.key + "=no_such_choice", p);
      ADD_FAILURE() << spec.key << " took a name it does not list";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(spec.choices), std::string::npos) << e.what();
    }
  }
  EXPECT_GE(choices, 18) << "the registry had 18 choices when they became enums";
}

// The registry's own checks: a key registered twice, or a section split in two (its YAML would repeat the map).
namespace {
struct Twice {
  double a = 0.0;
  double b = 0.0;
};
}  // namespace

TEST(Params, TheRegistryRefusesAKeyTwiceAndASectionSplitInTwo) {
  using tribo::param::number;
  using tribo::param::Section;
  EXPECT_THROW(tribo::param::Registry<Twice>(Section<Twice>{number(&Twice::a, "s.a", "1", 0, 1, "a"),
                                                            number(&Twice::b, "s.a", "1", 0, 1, "b")}),
               std::logic_error);
  EXPECT_THROW(tribo::param::Registry<Twice>(Section<Twice>{number(&Twice::a, "s.a", "1", 0, 1, "a"),
                                                            number(&Twice::b, "t.b", "1", 0, 1, "b"),
                                                            number(&Twice::b, "s.c", "1", 0, 1, "c")}),
               std::logic_error);
  EXPECT_THROW(tribo::param::Registry<Twice>(Section<Twice>{number(&Twice::a, "nosection", "1", 0, 1, "a")}),
               std::logic_error);
  const tribo::param::Registry<Twice> fine(Section<Twice>{number(&Twice::a, "s.a", "1", 0, 1, "a"),
                                                          number(&Twice::b, "s.b", "1", 0, 1, "b")});
  Twice t;
  fine.set("s.b=0.5", t);
  EXPECT_EQ(t.b, 0.5);
  EXPECT_EQ(fine.to_yaml(t), "s:\n  a: 0\n  b: 0.5\n");
}

TEST(Params, AProfilePathWithAxisInItGivesEachAxisItsOwnScan) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("tribo_profiles_" + std::to_string(::getpid()));
  for (int axis : {0, 1}) {
    std::filesystem::create_directories(dir / ("cal-" + std::to_string(axis)));
    std::ofstream out(dir / ("cal-" + std::to_string(axis)) / "profile.csv");
    tribo::write_profile_csv(out, tribo::ProfileSet::symmetric(tribo::FrictionProfile(0.005, 0.0, {10.0 + axis, 20.0 + axis})));
  }
  tribo::Params p;
  tribo::set_param("controller.profile=" + (dir / "cal-{axis}" / "profile.csv").string(), p);
  EXPECT_DOUBLE_EQ(tribo::controller_profile(p, 0).forward.values_n()[0], 10.0);
  EXPECT_DOUBLE_EQ(tribo::controller_profile(p, 1).forward.values_n()[0], 11.0);
  EXPECT_THROW(tribo::controller_profile(p, 2), std::exception) << "no scan of axis 2: refused, not another's";
  std::filesystem::remove_all(dir);
}
