#include <gtest/gtest.h>

#include "core/atomic_file.h"
#include "core/config.h"
#include "tests/test_support.h"
#include "tools/config_schema.h"

using itorl::core::Config;
using itorl::core::Error;
using nlohmann::json;

namespace {

json schema() {
  return {
      {"seed", 0}, {"name", "x"}, {"maze", {{"view_length", 5.0}, {"cells", 12}, {"on", true}}}};
}

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST(Config, DefaultsAreTheValues) {
  Config c(schema());
  EXPECT_EQ(c.get<double>("maze.view_length"), 5.0);
  EXPECT_EQ(c.get<int>("maze.cells"), 12);
}

TEST(Config, SetParsesNumbersBooleansAndBareStrings) {
  Config c(schema());
  c.set("maze.view_length=1.5");
  c.set("maze.on=false");
  c.set("name=maze/single/obs/coord");
  EXPECT_EQ(c.get<double>("maze.view_length"), 1.5);
  EXPECT_FALSE(c.get<bool>("maze.on"));
  EXPECT_EQ(c.get<std::string>("name"), "maze/single/obs/coord");
}

TEST(Config, UnknownKeyNamesTheNearestValidKey) {
  Config c(schema());
  const std::string m = message_of([&] { c.set("maze.view_lenght=3"); });
  EXPECT_NE(m.find("maze.view_lenght"), std::string::npos) << m;
  EXPECT_NE(m.find("did you mean 'maze.view_length'"), std::string::npos) << m;
  const std::string m2 = message_of([&] { c.merge(json{{"view_length", 3}}, "run.json"); });
  EXPECT_NE(m2.find("run.json"), std::string::npos) << m2;
  EXPECT_NE(m2.find("maze.view_length"), std::string::npos) << m2;
}

TEST(Config, WrongTypeIsRefusedWithKeyAndExpectedType) {
  Config c(schema());
  const std::string m = message_of([&] { c.set("maze.cells=abc"); });
  EXPECT_NE(m.find("maze.cells"), std::string::npos) << m;
  EXPECT_NE(m.find("expected an integer"), std::string::npos) << m;
  EXPECT_THROW(c.set("maze.cells=2.5"), Error);
  EXPECT_THROW(c.set("maze.on=1"), Error);
  c.set("maze.cells=10.0");  // an integral float is an integer
  EXPECT_EQ(c.get<int>("maze.cells"), 10);
  c.set("maze.view_length=2");  // an integer is a number
  EXPECT_EQ(c.get<double>("maze.view_length"), 2.0);
}

TEST(Config, IntegersOutOfRangeAreRefused) {
  Config c(schema());
  EXPECT_THROW(c.set("maze.cells=1e30"), Error);
  c.set("maze.cells=4294967308");  // fits the schema's int64, not an int
  const std::string m = message_of([&] { c.get<int>("maze.cells"); });
  EXPECT_NE(m.find("maze.cells"), std::string::npos) << m;
  EXPECT_NE(m.find("out of range"), std::string::npos) << m;
  c.set("seed=-1");
  EXPECT_THROW(c.get<uint64_t>("seed"), Error);
  EXPECT_EQ(c.get<int64_t>("seed"), -1);
}

TEST(Config, FailedMergeChangesNothing) {
  Config c(schema());
  EXPECT_THROW(c.merge(json{{"seed", 3}, {"maze", {{"bogus", 1}}}}, "f.json"), Error);
  EXPECT_EQ(c.get<int>("seed"), 0);
  EXPECT_FALSE(c.user_set("seed"));
}

TEST(Config, PresetFillsOnlyWhatTheUserDidNotSet) {
  Config c(schema());
  c.set("maze.cells=8");
  c.apply_preset(json{{"maze", {{"cells", 20}, {"view_length", 1.5}}}}, "preset");
  EXPECT_EQ(c.get<int>("maze.cells"), 8);
  EXPECT_EQ(c.get<double>("maze.view_length"), 1.5);
}

TEST(Config, FileParseErrorNamesFileAndLine) {
  itorl::testing::TempDir dir;
  const std::string path = dir.file("bad.json");
  itorl::core::write_file_atomic(path, "{\n  \"seed\": 1,\n  \"maze\": {\"cells\": }\n}\n");
  Config c(schema());
  const std::string m = message_of([&] { c.merge_file(path); });
  EXPECT_NE(m.find(path), std::string::npos) << m;
  EXPECT_NE(m.find("line 3"), std::string::npos) << m;
  EXPECT_NE(message_of([&] { c.merge_file(dir.file("missing.json")); }).find("cannot open"),
            std::string::npos);
}

TEST(Config, MalformedSetIsRefused) {
  Config c(schema());
  EXPECT_THROW(c.set("seed"), Error);
  EXPECT_THROW(c.set("=3"), Error);
  EXPECT_THROW(c.set("maze..cells=3"), Error);
}

TEST(ItorlConfig, SuitePresetSetsViewLengthByTask) {
  auto a = itorl::tools::load_config("", {"suite.name=maze/single/noobs/coord"});
  EXPECT_EQ(a.get<double>("maze.view_length"), 1.5);
  auto b = itorl::tools::load_config("", {"suite.name=maze/single/obs/coord"});
  EXPECT_EQ(b.get<double>("maze.view_length"), 5.0);
  auto c =
      itorl::tools::load_config("", {"suite.name=maze/single/noobs/coord", "maze.view_length=3"});
  EXPECT_EQ(c.get<double>("maze.view_length"), 3.0);
  auto d = itorl::tools::load_config("", {"suite.name=maze/multi/obs/coord", "suite.preset=small"});
  EXPECT_EQ(d.get<int>("suite.maps"), 12);
}

TEST(ItorlConfig, UnknownSuiteAndPresetAreErrors) {
  EXPECT_THROW(itorl::tools::load_config("", {"suite.name=maze/single/foo/coord"}), Error);
  EXPECT_THROW(itorl::tools::load_config("", {"suite.preset=huge"}), Error);
  // Coordinates and obstacles come from the suite name, not from keys.
  EXPECT_THROW(itorl::tools::load_config("", {"maze.obstacles=true"}), Error);
}

TEST(ItorlConfig, KeysMovedToTheDomainSectionStillLoadFromOldRunConfigs) {
  // Before 0.2 the maze's goal settings were suite.goal_offset and suite.max_goal_distance; the
  // committed run folders' config.json still say so.
  itorl::testing::TempDir dir;
  const std::string file = dir.file("config.json");
  itorl::core::write_file_atomic(file,
                                 R"({"suite": {"name": "maze/single/obs/coord", "goal_offset": 0.25,
                          "max_goal_distance": 7}})");
  const auto c = itorl::tools::load_config(file, {});
  EXPECT_EQ(c.get<double>("maze.goal_offset"), 0.25);
  EXPECT_EQ(c.get<int>("maze.max_goal_distance"), 7);
  EXPECT_FALSE(c.values().at("suite").contains("goal_offset"));
  const auto d = itorl::tools::load_config("", {"suite.max_goal_distance=3"});
  EXPECT_EQ(d.get<int>("maze.max_goal_distance"), 3);
}

TEST(ItorlConfig, TheSuitesDomainAddsItsSectionAndItsFirstPreset) {
  const auto c = itorl::tools::load_config("", {});
  EXPECT_TRUE(c.values().contains("maze"));
  EXPECT_EQ(c.get<std::string>("suite.preset"), "paper");  // the maze's first preset
  EXPECT_EQ(c.get<int>("suite.train_demos_per_map"), 261);
  const std::string e = message_of([] { itorl::tools::load_config("", {"maze.view_lenght=3"}); });
  EXPECT_NE(e.find("maze.view_length"), std::string::npos) << e;
  const std::string u =
      message_of([] { itorl::tools::load_config("", {"suite.name=maze/single/foo/coord"}); });
  EXPECT_NE(u.find("suite.name"), std::string::npos) << u;
  EXPECT_NE(u.find("maze/multi/obs/nocoord"), std::string::npos) << u;  // lists the known ones
}

TEST(EditDistance, CountsEdits) {
  EXPECT_EQ(itorl::core::edit_distance("kitten", "sitting"), 3u);
  EXPECT_EQ(itorl::core::edit_distance("", "abc"), 3u);
  EXPECT_EQ(itorl::core::edit_distance("same", "same"), 0u);
}
