// envs::SuiteRegistry: domains register suites; the registry refuses what would be ambiguous.

#include <gtest/gtest.h>

#include "core/error.h"
#include "envs/maze/maze_suite.h"
#include "envs/registry.h"

using namespace itorl;

namespace {

envs::Domain minimal(const std::string& name, const std::string& suite) {
  envs::Domain d;
  d.name = name;
  envs::SuiteEntry e;
  e.name = suite;
  e.label = suite;
  d.suites = {e};
  d.preset = [](const std::string&, const std::string&) { return nlohmann::json::object(); };
  d.make = [](const envs::SuiteOptions&, const nlohmann::json&) {
    return std::unique_ptr<envs::TaskSuite>();
  };
  return d;
}

std::string refusal(envs::SuiteRegistry& r, envs::Domain d) {
  try {
    r.add(std::move(d));
  } catch (const core::Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(SuiteRegistry, TheMazeIsRegisteredWithItsLabelsAndSplits) {
  const auto& r = envs::SuiteRegistry::global();
  EXPECT_EQ(r.domain_of("maze/single/obs/coord").name, "maze");
  EXPECT_EQ(r.suite("maze/multi/noobs/coord").label, "multi/noobs/coord");
  EXPECT_EQ(r.suite("maze/multi/noobs/coord").splits,
            (std::vector<std::string>{"seen", "new_demo", "new_map"}));
  EXPECT_EQ(r.suite("maze/single/noobs/nocoord").splits,
            (std::vector<std::string>{"seen", "new_demo"}));
  EXPECT_EQ(envs::suite_names().front(), "maze/single/noobs/coord");
}

TEST(SuiteRegistry, RefusesNamelessDuplicateAndIncompleteDomains) {
  envs::SuiteRegistry r;
  EXPECT_EQ(refusal(r, minimal("toy", "toy/a")), "");
  EXPECT_NE(refusal(r, minimal("toy", "toy/b")).find("registered already"), std::string::npos);
  EXPECT_NE(refusal(r, minimal("other", "toy/a")).find("toy/a"), std::string::npos);
  EXPECT_NE(refusal(r, minimal("", "x/a")).find("needs a name"), std::string::npos);
  EXPECT_NE(refusal(r, minimal("train", "x/a")).find("config section"), std::string::npos);
  auto no_make = minimal("y", "y/a");
  no_make.make = nullptr;
  EXPECT_NE(refusal(r, no_make).find("make()"), std::string::npos);
  auto bad_split = minimal("z", "z/a");
  bad_split.suites[0].splits = {"seen", "held_out"};
  EXPECT_NE(refusal(r, bad_split).find("held_out"), std::string::npos);
  auto twice = minimal("w", "w/a");
  twice.suites[0].splits = {"seen", "new_demo", "new_demo"};
  EXPECT_NE(refusal(r, twice).find("twice"), std::string::npos);
  EXPECT_NE(refusal(r, minimal("v", "elsewhere/a")).find("begins with 'v/'"), std::string::npos);
  EXPECT_NE(refusal(r, minimal("a.b", "a.b/x")).find("letters, digits"), std::string::npos);
  EXPECT_EQ(r.suite_names(), (std::vector<std::string>{"toy/a"}));
}

TEST(SuiteRegistry, ASuiteWithoutALabelIsLabelledByItsName) {
  envs::SuiteRegistry r;
  auto d = minimal("toy", "toy/a");
  d.suites[0].label.clear();
  r.add(d);
  EXPECT_EQ(r.suite("toy/a").label, "toy/a");
}

TEST(SuiteRegistry, AFactoryThatMakesNoSuiteIsAnErrorNamingTheSuite) {
  // The global registry's maze factory works; a domain whose factory returns nothing is refused
  // when the suite is built, not dereferenced.
  auto& g = envs::SuiteRegistry::global();
  if (!g.has_suite("nullfactory/a")) g.add(minimal("nullfactory", "nullfactory/a"));
  envs::SuiteOptions s;
  s.name = "nullfactory/a";
  try {
    envs::make_suite(s, nlohmann::json::object());
    FAIL();
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("nullfactory/a"), std::string::npos) << e.what();
  }
}

TEST(SuiteRegistry, UnknownSuiteOrPresetListsWhatIsKnown) {
  try {
    envs::suite_preset("maze/single/obstacles/coord", "paper");
    FAIL();
  } catch (const core::Error& e) {
    EXPECT_EQ(e.field(), "suite.name");
    EXPECT_NE(std::string(e.what()).find("maze/single/obs/coord"), std::string::npos);
  }
  try {
    envs::suite_preset("maze/single/obs/coord", "huge");
    FAIL();
  } catch (const core::Error& e) {
    EXPECT_EQ(e.field(), "suite.preset");
    EXPECT_NE(std::string(e.what()).find("tiny"), std::string::npos);
  }
}

TEST(SuiteRegistry, SuiteOptionsNameNoSuiteOfTheirOwnAndAnUnnamedOneIsRefused) {
  const envs::SuiteOptions none;
  EXPECT_TRUE(none.name.empty()) << "no domain is the interface's default";
  try {
    envs::validate(none);
    FAIL();
  } catch (const core::Error& e) {
    EXPECT_EQ(e.field(), "suite.name");
  }
  envs::SuiteOptions named = none;
  named.name = "maze/single/obs/coord";
  EXPECT_NO_THROW(envs::validate(named)) << "the default sizes are a valid suite";
}

TEST(SuiteRegistry, BuildsASuiteFromAConfigWithItsDomainSection) {
  nlohmann::json config = {{"suite", envs::SuiteOptions{}}, {"maze", {{"view_length", 2.5}}}};
  config["suite"]["name"] = "maze/single/obs/nocoord";
  const auto suite = envs::make_suite(config);
  const auto& maze = dynamic_cast<const envs::MazeSuite&>(*suite);
  EXPECT_EQ(maze.options().view_length, 2.5);
  EXPECT_TRUE(maze.options().obstacles);     // from the name
  EXPECT_FALSE(maze.options().coordinates);  // from the name
  EXPECT_EQ(suite->spec().observation_dim, 8);
  config["suite"]["maps"] = 0;
  EXPECT_THROW(envs::make_suite(config), core::Error);
}
