// Every input a fuzzer found (tests/fuzz/regressions/<target>/, copied from
// build-fuzz/findings/ by hand when the finding is fixed), replayed through the target's own
// entry point in the normal build: none may abort, throw past what the target catches (a
// clean core::Error), or take more than a few seconds (libFuzzer's -timeout is 10 s).
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#define LLVMFuzzerTestOneInput fuzz_demo_file_input
#include "tests/fuzz/fuzz_demo_file.cpp"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput fuzz_config_input
#include "tests/fuzz/fuzz_config.cpp"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput fuzz_study_file_input
#include "tests/fuzz/fuzz_study_file.cpp"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput fuzz_checkpoint_input
#include "tests/fuzz/fuzz_checkpoint.cpp"
#undef LLVMFuzzerTestOneInput

namespace {
namespace fs = std::filesystem;
using Target = int (*)(const uint8_t*, size_t);

// Replays every file of the target's regression folder; returns how many.
int replay(const std::string& target, Target run) {
  const fs::path dir = fs::path(ITORL_SOURCE_DIR) / "tests/fuzz/regressions" / target;
  int replayed = 0;
  if (!fs::exists(dir)) return 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    std::ifstream in(entry.path(), std::ios::binary);
    const std::vector<char> bytes((std::istreambuf_iterator<char>(in)),
                                  std::istreambuf_iterator<char>());
    const auto start = std::chrono::steady_clock::now();
    EXPECT_EQ(run(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()), 0) << entry.path();
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    EXPECT_LT(seconds, 5.0) << entry.path() << " took " << seconds << " s";
    ++replayed;
  }
  return replayed;
}

}  // namespace

TEST(FuzzRegressions, DemoFileInputsAreRefusedQuickly) {
  EXPECT_GE(replay("fuzz_demo_file", fuzz_demo_file_input), 1);
}

TEST(FuzzRegressions, ConfigInputsAreRefusedWithAnError) {
  EXPECT_GE(replay("fuzz_config", fuzz_config_input), 1);
}

TEST(FuzzRegressions, StudyFileInputsAreRefusedWithAnError) {
  replay("fuzz_study_file", fuzz_study_file_input);  // none found yet
}

TEST(FuzzRegressions, CheckpointInputsAreRefusedWithAnError) {
  EXPECT_GE(replay("fuzz_checkpoint", fuzz_checkpoint_input), 1);
}
