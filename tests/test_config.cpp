#include <gtest/gtest.h>

#include <functional>
#include <set>
#include <string>
#include <vector>

#include "core/atomic_file.h"
#include "core/config.h"
#include "experiment/config_schema.h"
#include "tests/test_support.h"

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
  auto a = itorl::experiment::load_config("", {"suite.name=maze/single/noobs/coord"});
  EXPECT_EQ(a.get<double>("maze.view_length"), 1.5);
  auto b = itorl::experiment::load_config("", {"suite.name=maze/single/obs/coord"});
  EXPECT_EQ(b.get<double>("maze.view_length"), 5.0);
  auto c = itorl::experiment::load_config(
      "", {"suite.name=maze/single/noobs/coord", "maze.view_length=3"});
  EXPECT_EQ(c.get<double>("maze.view_length"), 3.0);
  auto d =
      itorl::experiment::load_config("", {"suite.name=maze/multi/obs/coord", "suite.preset=small"});
  EXPECT_EQ(d.get<int>("suite.maps"), 12);
}

TEST(ItorlConfig, ManipAndPushersPresetsMeasureRItorInNormalisedUnits) {
  for (const std::string suite : {"manip/grasp", "manip/stack", "manip/multi"}) {
    auto c = itorl::experiment::load_config("", {"suite.name=" + suite});
    EXPECT_TRUE(c.get<bool>("reward.normalize")) << suite;
    EXPECT_EQ(c.values().at("reward").at("sign_actions"), nlohmann::json::array({3})) << suite;
  }
  EXPECT_TRUE(itorl::experiment::load_config("", {"suite.name=control/pusher"})
                  .get<bool>("reward.normalize"));
  // Reacher keeps its 2 cm unit; the maze its cells; the old behaviour is one key away.
  EXPECT_FALSE(itorl::experiment::load_config("", {"suite.name=control/reacher"})
                   .get<bool>("reward.normalize"));
  EXPECT_FALSE(itorl::experiment::load_config("", {"suite.name=maze/single/obs/coord"})
                   .get<bool>("reward.normalize"));
  auto off = itorl::experiment::load_config(
      "", {"suite.name=manip/grasp", "reward.normalize=false", "reward.sign_actions=[]"});
  EXPECT_FALSE(off.get<bool>("reward.normalize"));
  EXPECT_TRUE(off.values().at("reward").at("sign_actions").empty());
}

TEST(ItorlConfig, ReachersPresetsMeasureRItorInTheSuccessToleranceWithTheFingertipsVelocity) {
  for (const std::string preset : {"paper", "medium", "small", "tiny"}) {
    auto a = itorl::experiment::load_config(
        "", {"suite.name=control/reacher", "suite.preset=" + preset});
    EXPECT_EQ(a.get<double>("control.reacher_velocity_horizon"), 0.1) << preset;
    EXPECT_EQ(a.get<double>("reward.feature_scale"), 5.0) << preset;  // dm features / 5 = 2 cm
  }
  auto pusher = itorl::experiment::load_config("", {"suite.name=control/pusher"});
  EXPECT_EQ(pusher.get<double>("reward.feature_scale"), 1.0);
  auto set =
      itorl::experiment::load_config("", {"suite.name=control/reacher", "reward.feature_scale=2",
                                          "control.reacher_velocity_horizon=0"});
  EXPECT_EQ(set.get<double>("reward.feature_scale"), 2.0);
  EXPECT_EQ(set.get<double>("control.reacher_velocity_horizon"), 0.0);
}

// The robot domains' "medium": the training-demo count at which the imitator read new demos
// within the hour (issue 45, item 6), 400 held out; "paper" keeps the paper's 60 / 240.
TEST(ItorlConfig, TheRobotDomainsMediumPresetTrainsOn960DemosAndHoldsOut400) {
  for (const char* suite : {"manip/grasp", "manip/stack", "manip/collect", "manip/multi",
                            "control/reacher", "control/pusher"}) {
    const auto medium = itorl::experiment::load_config(
        "", {std::string("suite.name=") + suite, "suite.preset=medium"});
    EXPECT_EQ(medium.get<int>("suite.train_demos_per_map"), 960) << suite;
    EXPECT_EQ(medium.get<int>("suite.new_demos_per_map"), 400) << suite;
    const auto paper = itorl::experiment::load_config("", {std::string("suite.name=") + suite});
    EXPECT_EQ(paper.get<std::string>("suite.preset"), "paper") << suite;
    EXPECT_EQ(paper.get<int>("suite.train_demos_per_map"), 60) << suite;
  }
}

// A preset names the size of the whole run: "tiny" a minute's worth (networks, env steps,
// evaluations), "small" the reduced networks' recipe for 15 minutes, "paper" (and "medium")
// the paper's networks and budget. Each only under what the user set, for every method's own
// architectures.
TEST(ItorlConfig, TinyAndSmallSizeTheNetworksAndTheBudgetUnderWhatTheUserSet) {
  using itorl::experiment::load_config;
  const auto tiny = load_config("", {"suite.preset=tiny"});
  EXPECT_EQ(tiny.get<int>("actor.embed"), 32);
  EXPECT_EQ(tiny.get<int>("actor.cross_layers"), 1);
  EXPECT_EQ(tiny.get<int>("critic.hidden"), 64);
  EXPECT_EQ(tiny.get<int64_t>("train.env_steps"), 60000);
  EXPECT_EQ(tiny.get<int64_t>("train.eval_every"), 15000);
  EXPECT_EQ(tiny.get<double>("train.max_minutes"), 0.0) << "tiny is a step budget: reproducible";
  EXPECT_EQ(tiny.get<int>("suite.train_demos_per_map"), 8) << "the domain's data at tiny";
  const auto small = load_config("", {"suite.preset=small"});
  EXPECT_EQ(small.get<int>("actor.embed"), 64);
  EXPECT_EQ(small.get<int>("actor.cross_layers"), 3);
  EXPECT_EQ(small.get<int>("critic.cross_layers"), 2);
  EXPECT_EQ(small.get<double>("actor.dropout"), 0.0);
  EXPECT_EQ(small.get<double>("train.max_minutes"), 15.0);
  EXPECT_EQ(small.get<int>("train.updates_per_collect"), 2);
  EXPECT_EQ(small.get<double>("sac.actor_lr"), 1e-4);
  for (const char* preset : {"paper", "medium"}) {
    const auto big = load_config("", {std::string("suite.preset=") + preset});
    EXPECT_EQ(big.get<int>("actor.embed"), 128) << preset;
    EXPECT_EQ(big.get<int64_t>("train.env_steps"), 200000) << preset;
    EXPECT_EQ(big.get<double>("train.max_minutes"), 0.0) << preset;
  }
  const auto set = load_config(
      "", {"suite.preset=tiny", "actor.embed=16", "actor.heads=2", "train.env_steps=40"});
  EXPECT_EQ(set.get<int>("actor.embed"), 16);
  EXPECT_EQ(set.get<int64_t>("train.env_steps"), 40);
  EXPECT_EQ(set.get<int>("actor.feed_forward"), 64) << "the keys not set still take the size";
  // Each method's own architectures, and none for a network a method lacks.
  EXPECT_EQ(load_config("", {"suite.preset=tiny", "method=cbmrl"}).get<int>("actor.hidden"), 32);
  EXPECT_EQ(load_config("", {"suite.preset=tiny", "method=sac"}).get<int>("critic.hidden"), 64);
  const auto bc = load_config("", {"suite.preset=small", "method=trans_bc"});
  EXPECT_EQ(bc.get<int>("actor.decoder_layers"), 3);
  EXPECT_EQ(bc.values().at("critic"), json({{"arch", ""}})) << "no critic, no size";
  EXPECT_EQ(load_config("", {"suite.preset=tiny", "method=track"}).values().at("actor"),
            json({{"arch", ""}}));
  // A run's own config gets no preset: what it ran with stays.
  itorl::testing::TempDir dir;
  itorl::core::write_file_atomic(dir.file("config.json"),
                                 load_config("", {"suite.preset=paper"}).values().dump());
  EXPECT_EQ(itorl::experiment::load_run_config(dir.file("config.json"), {"suite.preset=tiny"})
                .get<int>("actor.embed"),
            128);
}

// The maze evaluates as the public reference does (episodes start U(±0.1) per axis from the
// demo's start); the robot domains keep 0 (they perturb their own starts); a user's 0 wins.
TEST(ItorlConfig, TheMazesPresetsEvaluateWithTheReferencesStartNoise) {
  for (const char* preset : {"paper", "medium", "small", "tiny"})
    EXPECT_EQ(itorl::experiment::load_config(
                  "", {"suite.name=maze/multi/obs/nocoord", std::string("suite.preset=") + preset})
                  .get<double>("eval.start_offset"),
              0.1)
        << preset;
  EXPECT_EQ(itorl::experiment::load_config("", {"suite.name=manip/grasp"})
                .get<double>("eval.start_offset"),
            0.0);
  EXPECT_EQ(itorl::experiment::load_config(
                "", {"suite.name=maze/single/noobs/coord", "eval.start_offset=0"})
                .get<double>("eval.start_offset"),
            0.0);
}

TEST(ItorlConfig, ARunsOwnConfigTakesTheDefaultsNotTheNewerPresetsForKeysItPredates) {
  // A Reacher run's config.json written before control/reacher's presets set these two keys.
  json written = itorl::experiment::load_config("", {"suite.name=control/reacher"}).values();
  written["reward"].erase("feature_scale");
  written["control"].erase("reacher_velocity_horizon");
  const itorl::testing::TempDir dir;
  itorl::core::write_file_atomic(dir.file("config.json"), written.dump(2));
  const Config run = itorl::experiment::load_run_config(dir.file("config.json"), {});
  EXPECT_EQ(run.get<double>("reward.feature_scale"), 1.0);  // as the run ran
  EXPECT_EQ(run.get<double>("control.reacher_velocity_horizon"), 0.0);
  EXPECT_EQ(run.get<double>("reward.alpha"), 200.0);  // what it recorded stays
  // The same file as a user's --config takes the presets, and --set beats both.
  const Config user = itorl::experiment::load_config(dir.file("config.json"), {});
  EXPECT_EQ(user.get<double>("reward.feature_scale"), 5.0);
  EXPECT_EQ(itorl::experiment::load_run_config(dir.file("config.json"), {"reward.feature_scale=3"})
                .get<double>("reward.feature_scale"),
            3.0);
}

TEST(ItorlConfig, UnknownSuiteAndPresetAreErrors) {
  EXPECT_THROW(itorl::experiment::load_config("", {"suite.name=maze/single/foo/coord"}), Error);
  EXPECT_THROW(itorl::experiment::load_config("", {"suite.preset=huge"}), Error);
  // Coordinates and obstacles come from the suite name, not from keys.
  EXPECT_THROW(itorl::experiment::load_config("", {"maze.obstacles=true"}), Error);
}

TEST(ItorlConfig, KeysMovedToTheDomainSectionStillLoadFromOldRunConfigs) {
  // Before 0.2 the maze's goal settings were suite.goal_offset and suite.max_goal_distance; the
  // committed run folders' config.json still say so.
  itorl::testing::TempDir dir;
  const std::string file = dir.file("config.json");
  itorl::core::write_file_atomic(file,
                                 R"({"suite": {"name": "maze/single/obs/coord", "goal_offset": 0.25,
                          "max_goal_distance": 7}})");
  const auto c = itorl::experiment::load_config(file, {});
  EXPECT_EQ(c.get<double>("maze.goal_offset"), 0.25);
  EXPECT_EQ(c.get<int>("maze.max_goal_distance"), 7);
  EXPECT_FALSE(c.values().at("suite").contains("goal_offset"));
  const auto d = itorl::experiment::load_config("", {"suite.max_goal_distance=3"});
  EXPECT_EQ(d.get<int>("maze.max_goal_distance"), 3);
}

TEST(ItorlConfig, TheSuitesDomainAddsItsSectionAndItsFirstPreset) {
  const auto c = itorl::experiment::load_config("", {});
  EXPECT_TRUE(c.values().contains("maze"));
  EXPECT_EQ(c.get<std::string>("suite.preset"), "paper");  // the maze's first preset
  EXPECT_EQ(c.get<int>("suite.train_demos_per_map"), 261);
  const std::string e =
      message_of([] { itorl::experiment::load_config("", {"maze.view_lenght=3"}); });
  EXPECT_NE(e.find("maze.view_length"), std::string::npos) << e;
  const std::string u =
      message_of([] { itorl::experiment::load_config("", {"suite.name=maze/single/foo/coord"}); });
  EXPECT_NE(u.find("suite.name"), std::string::npos) << u;
  EXPECT_NE(u.find("maze/multi/obs/nocoord"), std::string::npos) << u;  // lists the known ones
}

TEST(Config, ValuesOutsideTheirRangeAreRefusedNamingTheRangeAndTheSource) {
  Config c(schema());
  c.set_ranges({{"seed", "[0, 100]"}, {"maze", {{"view_length", "(0, 50]"}}}});
  EXPECT_EQ(c.range_of("maze.view_length"), "(0, 50]");
  EXPECT_EQ(c.range_of("maze.cells"), "");
  const std::string m = message_of([&] { c.set("maze.view_length=0"); });
  EXPECT_NE(m.find("--set: maze.view_length: value 0 is out of range (0, 50]"), std::string::npos)
      << m;
  EXPECT_NE(message_of([&] { c.set("seed=1e300"); }).find("out of range [0, 100]"),
            std::string::npos);
  EXPECT_NE(message_of([&] {
              c.merge({{"seed", -1}}, "run.json");
            }).find("run.json: seed"),
            std::string::npos);
  c.set("maze.view_length=50");  // the closed end is inside
  EXPECT_EQ(c.get<double>("maze.view_length"), 50.0);
  // A range for a key that is not numeric, or a malformed one, is a mistake of the schema.
  EXPECT_NE(message_of([&] {
              c.set_ranges({{"name", "[0, 1]"}});
            }).find("not a numeric key"),
            std::string::npos);
  EXPECT_NE(message_of([&] {
              c.set_ranges({{"seed", "0..1"}});
            }).find("malformed range"),
            std::string::npos);
  // Defaults outside a declared range are caught at once.
  EXPECT_NE(message_of([&] {
              c.set_ranges({{"maze", {{"cells", "[20, 30]"}}}});
            }).find("maze.cells"),
            std::string::npos);
}

namespace {

// Small networks, so that building them (the architectures' checks) is quick.
std::vector<std::string> small_networks(const std::string& method) {
  if (method == "sac") return {"actor.hidden=8", "critic.hidden=8"};
  if (method == "cbmrl")
    return {"actor.embed=8",  "actor.hidden=8",  "actor.mlp=8",
            "critic.embed=8", "critic.hidden=8", "critic.mlp=8"};
  std::vector<std::string> out;
  for (const char* section : {"actor", "critic"}) {
    if (method == "trans_bc" && std::string(section) == "critic") continue;
    const std::string s = section;
    for (const char* k : {"embed=8", "heads=2", "feed_forward=8", "encoder_layers=1"})
      out.push_back(s + "." + k);
    out.push_back(s + (method == "daac" ? ".cross_layers=1" : ".decoder_layers=1"));
  }
  return out;
}

}  // namespace

// Every numeric key of the schema, for each method (its architectures' options) and domain (its
// section): 0, -1, a huge value and NaN are each refused with an error naming the key (and, for
// the framework's keys, the range), or accepted as meaningful. A huge value never is.
TEST(ItorlConfig, EveryNumericKeyRefusesMeaninglessValuesNamingIt) {
  int checked = 0;
  std::set<std::string> seen;  // each key once: the framework's and a domain's are shared
  for (const std::string method : {"daac", "dcrl", "trans_bc", "cbmrl", "sac"}) {
    for (const std::string suite : {"maze/multi/obs/coord", "manip/multi", "control/reacher"}) {
      if (method == "sac" && suite != "control/reacher") continue;
      std::vector<std::string> base = {"method=" + method, "suite.name=" + suite,
                                       "suite.preset=tiny"};
      for (const auto& n : small_networks(method)) base.push_back(n);
      const Config config = itorl::experiment::load_config("", base);
      const std::string domain = suite.substr(0, suite.find('/'));
      for (const auto& key : config.keys()) {
        if (!config.at(key).is_number()) continue;
        const std::string section = key.substr(0, key.find('.'));
        const bool network = section == "actor" || section == "critic";
        if (!seen.insert(network ? method + ":" + key : key).second) continue;
        const bool framework = !network && section != domain;
        if (framework) {
          EXPECT_NE(config.range_of(key), "") << key << " has no declared range";
        }
        for (const std::string bad : {"0", "-1", "1e300", "nan"}) {
          auto sets = base;
          // A key that means something only beside another (the weights of normalised
          // distances) is tried where it means something.
          if (key == "reward.action_weight") sets.push_back("reward.normalize=true");
          sets.push_back(key + "=" + bad);
          std::string error;
          try {
            itorl::experiment::check_config(itorl::experiment::load_config("", sets));
          } catch (const Error& e) {
            error = e.what();
          }
          ++checked;
          if (error.empty()) {
            EXPECT_NE(bad, "1e300")
                << method << " on " << suite << ": " << key << "=1e300 accepted";
            EXPECT_NE(bad, "nan") << key << "=nan accepted";
            continue;
          }
          EXPECT_TRUE(error.find(key) != std::string::npos ||
                      (network && error.find(section) != std::string::npos))
              << key << "=" << bad << ": " << error;
          if (framework && bad != "nan") {
            EXPECT_NE(error.find(config.range_of(key)), std::string::npos)
                << key << "=" << bad << ": " << error;
          }
        }
      }
    }
  }
  EXPECT_GT(checked, 300);
}

TEST(ItorlConfig, SacOptimizerIsRmspropOrAdamAndAnythingElseIsRefusedBeforeTraining) {
  const std::vector<std::string> base = {"method=sac", "suite.name=control/reacher",
                                         "suite.preset=tiny"};
  EXPECT_EQ(itorl::experiment::load_config("", base).get<std::string>("sac.optimizer"), "rmsprop");
  auto adam = base;
  adam.push_back("sac.optimizer=adam");
  EXPECT_NO_THROW(itorl::experiment::check_config(itorl::experiment::load_config("", adam)));
  auto sgd = base;
  sgd.push_back("sac.optimizer=sgd");
  const std::string e =
      message_of([&] { itorl::experiment::check_config(itorl::experiment::load_config("", sgd)); });
  EXPECT_NE(e.find("sac.optimizer"), std::string::npos) << e;
  EXPECT_NE(e.find("\"adam\""), std::string::npos) << e;
}

TEST(EditDistance, CountsEdits) {
  EXPECT_EQ(itorl::core::edit_distance("kitten", "sitting"), 3u);
  EXPECT_EQ(itorl::core::edit_distance("", "abc"), 3u);
  EXPECT_EQ(itorl::core::edit_distance("same", "same"), 0u);
}
