// libFuzzer target: the run layer's config loader (experiment::load_config). The input's first
// line is a config file's text, every further line one --set assignment. A clean core::Error
// is the only acceptable outcome.

#include <cstdint>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "experiment/config_schema.h"
#include "fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  // Plugins are shared libraries: loading whatever path an input names is not the parser's
  // business (and would run foreign code).
  if (text.find("plugin") != std::string::npos) return 0;
  std::istringstream in(text);
  std::string first, line;
  std::getline(in, first);
  std::vector<std::string> sets;
  while (std::getline(in, line)) sets.push_back(line);
  const std::string file =
      itorl::fuzz::as_file(reinterpret_cast<const uint8_t*>(first.data()), first.size(), ".json");
  try {
    const itorl::core::Config config = itorl::experiment::load_config(file, sets);
    (void)config.values().dump();
  } catch (const itorl::core::Error&) {
  }
  return 0;
}
