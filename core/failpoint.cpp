#include "core/failpoint.h"

#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <map>
#include <memory>
#include <string>

#include "core/error.h"
#include "core/metrics.h"

namespace itorl::core {
namespace {

// Every failpoint the code has (failpoint.h lists where each is).
const char* const kNames[] = {"collector.nan_reward",          "replay.nan_reward",
                              "trainer.kill_after_evaluation", "trainer.hang",
                              "trainer.kill_mid_update",       "checkpoint.kill_mid_write",
                              "checkpoint.slow_write",         "run.kill_before_final"};

struct Point {
  int64_t threshold = 0;
  std::atomic<int64_t> calls{0};
};

struct Table {
  std::map<std::string, std::unique_ptr<Point>> points;
  std::string error;  // why ITORL_FAILPOINTS was refused; then no failpoint fires
};

bool known(const std::string& name) {
  for (const char* k : kNames)
    if (name == k) return true;
  return false;
}

std::string known_list() {
  std::string out;
  for (const char* k : kNames) out += (out.empty() ? "" : ", ") + std::string(k);
  return out;
}

// "name" or "name=N" with N a whole number from 1; the reason it is neither, or "".
std::string parse_item(const std::string& item, Table& t) {
  const auto eq = item.find('=');
  const std::string name = item.substr(0, eq);
  if (!known(name))
    return "unknown failpoint '" + name + "' (expected one of " + known_list() + ")";
  int64_t threshold = 1;
  if (eq != std::string::npos) {
    const std::string count = item.substr(eq + 1);
    char* end = nullptr;
    errno = 0;
    const long long n = count.empty() ? 0 : std::strtoll(count.c_str(), &end, 10);
    if (count.empty() || *end != '\0' || errno == ERANGE || n < 1 || count[0] == '+' ||
        count[0] == ' ')
      return "'" + item + "': expected " + name + "=N with N a whole number from 1";
    threshold = n;
  }
  auto p = std::make_unique<Point>();
  p->threshold = threshold;
  t.points[name] = std::move(p);
  return "";
}

// Parsed once; never changes afterwards (lookups need no lock).
const Table& table() {
  static const Table* parsed = [] {
    auto* t = new Table;
    const char* env = std::getenv("ITORL_FAILPOINTS");
    if (!env || !*env) return t;
    for (const std::string& item : split_csv(env))  // empty items too: refused
      if (const std::string why = parse_item(item, *t); !why.empty()) {
        t->error = why;
        t->points.clear();
        break;
      }
    return t;
  }();
  return *parsed;
}

}  // namespace

void check_failpoints() {
  const Table& t = table();
  if (!t.error.empty()) throw Error("ITORL_FAILPOINTS", "", t.error);
}

bool failpoint(const char* name) {
  const auto& points = table().points;
  if (points.empty()) return false;
  const auto it = points.find(name);
  if (it == points.end()) return false;
  return ++it->second->calls >= it->second->threshold;
}

}  // namespace itorl::core
