// libFuzzer target: bytes → a study file (benchmarks/studies/*.json) → tools::read_study. A
// clean core::Error is the only acceptable outcome.

#include <cstdint>
#include <string>

#include "core/error.h"
#include "fuzz_input.h"
#include "tools/study_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  if (text.find("plugin") != std::string::npos) return 0;  // see fuzz_config.cpp
  const std::string file = itorl::fuzz::as_file(data, size, ".json");
  try {
    const itorl::tools::Study study = itorl::tools::read_study(file);
    (void)study.config.dump();
  } catch (const itorl::core::Error&) {
  }
  return 0;
}
