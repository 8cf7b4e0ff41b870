#include "core/json_text.h"

#include "core/atomic_file.h"
#include "core/error.h"

namespace itorl::core {
namespace {

// "line L, column C" of byte `offset` of `text` (both counted from 1).
std::string position(const std::string& text, size_t offset) {
  size_t line = 1, column = 1;
  for (size_t i = 0; i < offset && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  return "line " + std::to_string(line) + ", column " + std::to_string(column);
}

// The offset of the first bracket that opens level kMaxJsonDepth + 1, or npos. Brackets inside
// strings do not count; text that is not JSON is left to the parser to refuse.
size_t too_deep_at(const std::string& text) {
  int depth = 0;
  bool in_string = false, escaped = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (escaped)
        escaped = false;
      else if (c == '\\')
        escaped = true;
      else if (c == '"')
        in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxJsonDepth) return i;
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return std::string::npos;
}

}  // namespace

void check_json_depth(const std::string& text, const std::string& file, const std::string& field) {
  const size_t deep = too_deep_at(text);
  if (deep != std::string::npos)
    throw Error(file, field,
                "invalid JSON at " + position(text, deep) + ": nested deeper than " +
                    std::to_string(kMaxJsonDepth) + " levels of arrays and objects");
}

nlohmann::json parse_json(const std::string& text, const std::string& file,
                          const std::string& field) {
  check_json_depth(text, file, field);
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    // e.byte is 1 + the offset of the byte the parser stopped at.
    throw Error(file, field,
                "invalid JSON at " + position(text, e.byte > 0 ? e.byte - 1 : 0) + ": " + e.what());
  } catch (const nlohmann::json::exception& e) {
    // Not a syntax error: a number beyond double's range (found by fuzz_study_file).
    throw Error(file, field, std::string("invalid JSON: ") + e.what());
  }
}

nlohmann::json read_json_file(const std::string& path) { return parse_json(read_file(path), path); }

nlohmann::json parse_json_or_discarded(const std::string& text) {
  if (too_deep_at(text) != std::string::npos)
    return nlohmann::json(nlohmann::json::value_t::discarded);
  return nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
}

}  // namespace itorl::core
