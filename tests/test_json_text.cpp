#include "core/json_text.h"

#include <gtest/gtest.h>

#include <string>

#include "core/error.h"

using itorl::core::Error;
using itorl::core::kMaxJsonDepth;
using itorl::core::parse_json;
using itorl::core::parse_json_or_discarded;
using nlohmann::json;

namespace {

// `depth` nested arrays around a 1: depth 1 is "[1]".
std::string nested(int depth) { return std::string(depth, '[') + "1" + std::string(depth, ']'); }

std::string message_of(const std::string& text) {
  try {
    (void)parse_json(text, "x.json", "field");
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST(JsonText, ParsesWhatTheJsonLibraryParses) {
  const std::string text = R"({"a": [1, {"b": "x"}], "c": null, "d": -2.5e3})";
  EXPECT_EQ(parse_json(text, "x.json"), json::parse(text));
}

TEST(JsonText, NestingAtTheLimitIsReadAndOneLevelDeeperIsRefusedAtItsBracket) {
  EXPECT_NO_THROW((void)parse_json(nested(kMaxJsonDepth), "x.json"));
  const std::string deeper = "{\"a\":\n" + nested(kMaxJsonDepth) + "}";  // the object is level 1
  EXPECT_EQ(message_of(deeper),
            "x.json: field: invalid JSON at line 2, column 100: nested deeper than 100 levels of "
            "arrays and objects");
}

TEST(JsonText, AHundredThousandLevelsAreRefusedNotACrash) {
  // Copying or printing such a value recursed once per level and overflowed the stack.
  EXPECT_NE(message_of(nested(100000)).find("nested deeper than 100"), std::string::npos);
  EXPECT_NE(message_of(std::string(100000, '{')).find("nested deeper than 100"), std::string::npos);
}

TEST(JsonText, BracketsInsideStringsDoNotCount) {
  const std::string brackets(1000, '[');
  const std::string text = R"({"a": "\")" + brackets + R"(\\", "b": ")" + brackets + "\"}";
  const json j = parse_json(text, "x.json");
  EXPECT_EQ(j["a"], "\"" + brackets + "\\");
  EXPECT_EQ(j["b"], brackets);
}

TEST(JsonText, ASyntaxErrorNamesTheFileTheFieldTheLineAndTheColumn) {
  const std::string m = message_of("{\n  \"a\": }");
  EXPECT_EQ(m.rfind("x.json: field: invalid JSON at line 2, column 8: ", 0), 0u) << m;
}

TEST(JsonText, ANumberBeyondDoublesRangeIsAnError) {
  EXPECT_NE(message_of("[1e999]").find("x.json: field: invalid JSON"), std::string::npos);
}

TEST(JsonText, TheLenientFormIsDiscardedWhereTheStrictOneThrows) {
  EXPECT_TRUE(parse_json_or_discarded(nested(100000)).is_discarded());
  EXPECT_TRUE(parse_json_or_discarded("{\"a\": }").is_discarded());
  EXPECT_TRUE(parse_json_or_discarded("oops").is_discarded());
  EXPECT_EQ(parse_json_or_discarded("[1, 2]"), json::array({1, 2}));
}

TEST(JsonText, CheckDepthLetsShallowTextThatIsNotJsonThrough) {
  EXPECT_NO_THROW(itorl::core::check_json_depth("a bare [word", "--set"));
  EXPECT_THROW(itorl::core::check_json_depth(nested(kMaxJsonDepth + 1), "--set"), Error);
}
