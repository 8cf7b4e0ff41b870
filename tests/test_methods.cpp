// Every method of the `method` key trains for a few updates on the tiny preset through the same
// `itorl train` path, and reports its parameter counts.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "core/atomic_file.h"
#include "core/metrics.h"
#include "tests/test_support.h"

using itorl::testing::run_itorl;
using itorl::testing::TempDir;

namespace {

const std::string kCommon =
    " --set suite.preset=tiny --set threads=1 --set train.envs=4 --set train.warmup_steps=40"
    " --set train.env_steps=120 --set train.eval_every=80 --set eval.episodes=2"
    " --set eval.envs=2 --set sac.batch_size=40";

// Tiny networks, in each architecture's own keys.
std::string sizes(const std::string& arch, const char* section) {
  const std::string s = std::string(" --set ") + section + ".";
  if (arch == "da")
    return s + "embed=16" + s + "heads=2" + s + "encoder_layers=1" + s + "cross_layers=1" + s +
           "feed_forward=32";
  if (arch == "transformer")
    return s + "embed=16" + s + "heads=2" + s + "encoder_layers=1" + s + "decoder_layers=1" + s +
           "feed_forward=32";
  if (arch == "mlp") return s + "hidden=16" + s + "layers=1";
  return s + "embed=16" + s + "hidden=16" + s + "layers=1" + s + "mlp=32";  // gru
}

struct Case {
  const char* method;
  const char* actor;
  const char* critic;  // "" for none
};
// ctest lists the case by its method, not as a byte dump.
void PrintTo(const Case& c, std::ostream* os) { *os << c.method; }

class Method : public ::testing::TestWithParam<Case> {};

}  // namespace

TEST_P(Method, TrainsAFewUpdatesThroughItorlTrain) {
  const Case c = GetParam();
  TempDir dir;
  const std::string run = dir.file("run");
  std::string args =
      "train --run " + run + kCommon + " --set method=" + c.method + sizes(c.actor, "actor");
  // Plain SAC draws its episodes from the env (Gymnasium's reset): a suite whose env can.
  if (std::string(c.method) == "sac")
    args += " --set suite.name=control/reacher --set control.reveal_goal=true";
  if (*c.critic) args += sizes(c.critic, "critic");
  const auto r = run_itorl(args);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find(std::string(c.actor) + " actor "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("parameters"), std::string::npos) << r.out;
  if (!*c.critic) {
    EXPECT_NE(r.out.find("no critic"), std::string::npos) << r.out;
  }
  EXPECT_TRUE(std::filesystem::exists(run + "/final.json"));
  const auto m = itorl::core::read_metrics_csv(run + "/metrics.csv");
  ASSERT_FALSE(m.rows.empty());
  EXPECT_GT(m.column("updates").back(), 0);
  const std::string loss = *c.critic ? "critic_loss" : "bc_loss";
  EXPECT_TRUE(std::isfinite(m.column(loss).back())) << loss;
  // The method's settings are in the run's config (the ablations' reward flags included).
  const std::string config = itorl::core::read_file(run + "/config.json");
  EXPECT_NE(config.find(std::string("\"arch\": \"") + c.actor + "\""), std::string::npos);
  const std::string method = c.method;
  if (method == "daac_no_itor_reward" || method == "dcrl" || method == "cbmrl") {
    EXPECT_NE(config.find("\"itor\": false"), std::string::npos) << config;
  }
  if (method == "daac_no_clip") {
    EXPECT_NE(config.find("\"clip\": false"), std::string::npos) << config;
  }
  if (method == "daac_reference") {  // the reference's training choices, all at once
    for (const char* key :
         {"\"privileged\": true", "\"values\": \"state_action\"", "\"action_scale\": 1.2",
          "\"per_demo\": 100000", "\"failure_weighted\": 0.9", "\"timeout_terminal\": true",
          "\"layout\": \"reference\""})
      EXPECT_NE(config.find(key), std::string::npos) << key << " in " << config;
  }
  if (method == "sac") {  // its settings beat the domain's preset (α = 200 for robot tasks)
    EXPECT_NE(config.find("\"starts\": \"env\""), std::string::npos) << config;
    EXPECT_NE(config.find("\"alpha\": 1.0"), std::string::npos) << config;
  }
  // A trained run of any method evaluates and plots, and draws its episode: with the attention
  // map where the actor has attention, else the path alone and a warning that says so.
  EXPECT_EQ(run_itorl("eval --run " + run + " --episodes 2").code, 0);
  const auto drawn = run_itorl("render --run " + run + " --out " + dir.file("e.png") +
                               " --attention " + dir.file("a.png"));
  EXPECT_EQ(drawn.code, 0) << drawn.out;
  EXPECT_TRUE(std::filesystem::exists(dir.file("e.png"))) << drawn.out;
  const bool attends = std::string(c.actor) != "gru" && std::string(c.actor) != "mlp";
  EXPECT_EQ(std::filesystem::exists(dir.file("a.png")), attends) << drawn.out;
  if (!attends) {
    EXPECT_NE(drawn.out.find("no attention to draw"), std::string::npos) << drawn.out;
  }
  EXPECT_EQ(run_itorl("plot --run " + run).code, 0);
}

INSTANTIATE_TEST_SUITE_P(
    AllMethods, Method,
    ::testing::Values(Case{"daac", "da", "da"}, Case{"dcrl", "transformer", "transformer"},
                      Case{"trans_bc", "transformer", ""}, Case{"cbmrl", "gru", "gru"},
                      Case{"daac_transformer", "transformer", "transformer"},
                      Case{"daac_no_itor_reward", "da", "da"}, Case{"daac_no_clip", "da", "da"},
                      Case{"daac_reference", "da", "da"}, Case{"sac", "mlp", "mlp"}),
    [](const ::testing::TestParamInfo<Case>& param) { return std::string(param.param.method); });

TEST(Methods, PlainSacOnASuiteWhoseEnvCannotDrawItsOwnEpisodesIsRefusedNamingTheKey) {
  TempDir dir;
  const auto r = run_itorl("train --run " + dir.file("run") + kCommon + " --set method=sac" +
                           sizes("mlp", "actor") + sizes("mlp", "critic"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("train.starts"), std::string::npos) << r.out;
}

TEST(Methods, AnotherArchitecturesKeyIsRefusedWithTheNearestOne) {
  TempDir dir;
  // decoder_layers is the transformer's; cbmrl's gru actor has `layers`.
  const auto r = run_itorl("train --run " + dir.file("run") + kCommon +
                           " --set method=cbmrl --set actor.decoder_layers=2");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("actor.decoder_layers"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir.file("run/config.json")));
}

TEST(Methods, UnknownMethodOrArchitectureIsNamed) {
  TempDir dir;
  auto r = run_itorl("train --run " + dir.file("run") + " --set method=dcrl2");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("unknown method 'dcrl2'"), std::string::npos) << r.out;
  r = run_itorl("train --run " + dir.file("run") + " --set actor.arch=lstm");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("actor.arch"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("transformer"), std::string::npos) << r.out;  // the known ones listed
}

TEST(Plugins, MissingOrBrokenPluginGivesAClearError) {
  TempDir dir;
  auto r = run_itorl("train --run " + dir.file("run") + " --plugin " + dir.file("nope.so"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("nope.so"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("no such file"), std::string::npos) << r.out;
  // Not a shared library at all.
  itorl::core::write_file_atomic(dir.file("junk.so"), "not an ELF file\n");
  r = run_itorl("train --run " + dir.file("run") + " --plugin " + dir.file("junk.so"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("cannot load"), std::string::npos) << r.out;
  // A real library that registers nothing.
  r = run_itorl("train --run " + dir.file("run") + " --plugin " + ITORL_CORE_LIB);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("registers no architecture"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir.file("run/config.json")));
}
