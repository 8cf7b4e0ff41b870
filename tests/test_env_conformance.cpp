// The conformance check (envs/conformance.h) on every registered suite at its tiny preset: a
// new domain is held to envs/env.h's contract without a test of its own.

#include <gtest/gtest.h>

#include <filesystem>

#include "envs/conformance.h"
#include "envs/registry.h"
#include "test_support.h"

using namespace itorl;

namespace {

class Conformance : public ::testing::TestWithParam<std::string> {};

std::string smallest_preset(const std::string& suite) {
  const auto& presets = envs::SuiteRegistry::global().domain_of(suite).presets;
  for (const auto& p : presets)
    if (p == "tiny") return p;
  return presets.back();
}

}  // namespace

TEST_P(Conformance, SuiteKeepsTheEnvContract) {
  const std::string name = GetParam();
  const auto suite = envs::make_preset_suite(name, smallest_preset(name));
  const core::DemoSet demos = suite->generate(3, nullptr);
  const itorl::testing::TempDir dir;
  const std::string picture = dir.file("picture.png");
  const envs::ConformanceReport report = envs::check_conformance(*suite, demos, 5, picture);
  for (const auto& f : report.failures)
    ADD_FAILURE() << name << ": " << f.check << ": " << f.message;
  EXPECT_GE(report.checks, 9);
  EXPECT_TRUE(std::filesystem::exists(picture));
}

std::string suite_case_name(const ::testing::TestParamInfo<std::string>& info) {
  std::string s = info.param;
  for (char& c : s)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return s;
}

INSTANTIATE_TEST_SUITE_P(EveryRegisteredSuite, Conformance,
                         ::testing::ValuesIn(envs::suite_names()), suite_case_name);
