#include "core/config.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <functional>

#include "core/atomic_file.h"
#include "core/json_text.h"

namespace itorl::core {
using nlohmann::json;

namespace {

std::string type_name(const json& v) {
  switch (v.type()) {
    case json::value_t::boolean:
      return "a boolean";
    case json::value_t::number_integer:
    case json::value_t::number_unsigned:
      return "an integer";
    case json::value_t::number_float:
      return "a number";
    case json::value_t::string:
      return "a string";
    case json::value_t::array:
      return "an array";
    case json::value_t::object:
      return "an object";
    default:
      return "null";
  }
}

// Whether `value` may replace `schema`'s default: same JSON type, except that an integer may
// stand for a number and a float with an integral value for an integer.
bool compatible(const json& schema, const json& value) {
  if (schema.is_null()) return true;
  if (schema.is_number_float()) return value.is_number();
  if (schema.is_number_integer()) {
    if (value.is_number_integer()) return true;
    if (!value.is_number_float()) return false;
    const double d = value.get<double>();
    return std::abs(d) < 9.2e18 && d == std::trunc(d);  // integral and within int64
  }
  if (schema.is_array()) {
    if (!value.is_array()) return false;
    if (schema.empty()) return true;
    return std::all_of(value.begin(), value.end(),
                       [&](const json& e) { return compatible(schema.front(), e); });
  }
  return schema.type() == value.type();
}

void collect_keys(const json& node, const std::string& prefix, std::vector<std::string>& out) {
  for (auto it = node.begin(); it != node.end(); ++it) {
    const std::string key = prefix.empty() ? it.key() : prefix + "." + it.key();
    out.push_back(key);
    if (it->is_object()) collect_keys(*it, key, out);
  }
}

std::vector<std::string> split_dots(const std::string& key) {
  std::vector<std::string> parts;
  size_t start = 0;
  while (true) {
    const size_t dot = key.find('.', start);
    parts.push_back(key.substr(start, dot - start));
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  return parts;
}

// "a.b" as the JSON pointer "/a/b".
json::json_pointer pointer(const std::string& dotted) {
  std::string p = "/" + dotted;
  std::replace(p.begin(), p.end(), '.', '/');
  return json::json_pointer(p);
}

}  // namespace

size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] != b[j - 1] ? 1 : 0)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

Config::Config(json defaults) : schema_(std::move(defaults)), values_(schema_) {
  if (!schema_.is_object()) throw Error("config defaults must be a JSON object");
}

std::vector<std::string> Config::keys() const {
  std::vector<std::string> out;
  collect_keys(schema_, "", out);
  std::sort(out.begin(), out.end());
  return out;
}

std::string Config::nearest_key(const std::string& key) const {
  std::string best;
  size_t best_distance = SIZE_MAX;
  for (const auto& candidate : keys()) {
    // Compare whole paths, and also the last part alone so "view_lenght" finds "maze.view_length".
    const std::string last = candidate.substr(candidate.rfind('.') + 1);
    const size_t d = std::min(edit_distance(key, candidate), edit_distance(key, last) + 1);
    if (d < best_distance) {
      best_distance = d;
      best = candidate;
    }
  }
  return best;
}

void Config::merge_into(json& target, const json& schema, const json& values,
                        const std::string& prefix, const std::string& source, bool preset) {
  if (!values.is_object())
    throw Error(source, prefix, "expected a JSON object, got " + type_name(values));
  for (auto it = values.begin(); it != values.end(); ++it) {
    const std::string key = prefix.empty() ? it.key() : prefix + "." + it.key();
    if (!schema.contains(it.key()))
      throw Error(source, key, "unknown key (did you mean '" + nearest_key(key) + "'?)");
    const json& expected = schema.at(it.key());
    if (expected.is_object()) {
      merge_into(target[it.key()], expected, *it, key, source, preset);
      continue;
    }
    // Out of range first: 1e300 for an integer key is a range error, not a type error.
    if (expected.is_number() && it->is_number()) check_in_range(key, *it, source);
    if (!compatible(expected, *it))
      throw Error(source, key,
                  "expected " + type_name(expected) + " (default " + expected.dump() + "), got " +
                      it->dump());
    if (preset && user_keys_.count(key)) continue;
    target[it.key()] =
        expected.is_number_integer() && it->is_number_float() ? json(it->get<int64_t>()) : *it;
    if (!preset) user_keys_.insert(key);
  }
}

void Config::set_ranges(const json& ranges) {
  std::vector<std::pair<std::string, const json*>> leaves;
  std::function<void(const json&, const std::string&)> walk = [&](const json& node,
                                                                  const std::string& prefix) {
    for (auto it = node.begin(); it != node.end(); ++it) {
      const std::string key = prefix.empty() ? it.key() : prefix + "." + it.key();
      if (it->is_object())
        walk(*it, key);
      else
        leaves.emplace_back(key, &*it);
    }
  };
  if (!ranges.is_object()) throw Error("", "", "config ranges must be a JSON object");
  walk(ranges, "");
  for (const auto& [key, leaf] : leaves) {
    const json* node = &schema_;
    for (const auto& part : split_dots(key)) {
      node = node->is_object() && node->contains(part) ? &node->at(part) : nullptr;
      if (!node) break;
    }
    if (!node || !node->is_number())
      throw Error("", key, "a range is declared for it, but it is not a numeric key of the schema");
    const std::string text = leaf->is_string() ? leaf->get<std::string>() : std::string();
    Range r{};
    r.text = text;
    const size_t comma = text.find(',');
    bool ok = text.size() >= 5 && (text.front() == '[' || text.front() == '(') &&
              (text.back() == ']' || text.back() == ')') && comma != std::string::npos;
    if (ok) {
      r.lo_open = text.front() == '(';
      r.hi_open = text.back() == ')';
      char* end = nullptr;
      const std::string lo = text.substr(1, comma - 1), hi = text.substr(comma + 1);
      r.lo = std::strtod(lo.c_str(), &end);
      ok = end != lo.c_str();
      r.hi = std::strtod(hi.c_str(), &end);
      ok = ok && end != hi.c_str() && r.lo <= r.hi;
    }
    if (!ok)
      throw Error("", key,
                  "malformed range '" + text + "' (expected an interval such as \"[0, 1)\")");
    ranges_[key] = r;
  }
  for (const auto& [key, leaf] : leaves) check_in_range(key, at(key), "the defaults");
}

std::string Config::range_of(const std::string& key) const {
  const auto it = ranges_.find(key);
  return it == ranges_.end() ? std::string() : it->second.text;
}

void Config::check_in_range(const std::string& key, const json& value,
                            const std::string& source) const {
  const auto it = ranges_.find(key);
  if (it == ranges_.end() || !value.is_number()) return;
  const Range& r = it->second;
  const double v = value.get<double>();
  const bool above = r.lo_open ? v > r.lo : v >= r.lo;
  const bool below = r.hi_open ? v < r.hi : v <= r.hi;
  if (!above || !below)  // NaN fails both
    throw Error(source, key, "value " + value.dump() + " is out of range " + r.text);
}

void Config::rename_key(const std::string& from, const std::string& to) {
  renamed_keys_.emplace_back(from, to);
}

json Config::renamed(const json& values) const {
  if (renamed_keys_.empty() || !values.is_object()) return values;
  json out = values;
  for (const auto& [from, to] : renamed_keys_) {
    const json::json_pointer old_path = pointer(from), new_path = pointer(to);
    if (!out.contains(old_path)) continue;
    // The new key's parents must be objects (or absent) to take the value.
    for (json::json_pointer p = new_path.parent_pointer(); !p.empty(); p = p.parent_pointer())
      if (out.contains(p) && !out[p].is_object())
        throw Error("", p.to_string().substr(1),
                    "expected a JSON object, got " + type_name(out[p]));
    if (!out.contains(new_path)) out[new_path] = out[old_path];
    out[old_path.parent_pointer()].erase(old_path.back());
    if (out[old_path.parent_pointer()].empty() && !old_path.parent_pointer().empty())
      out[old_path.parent_pointer().parent_pointer()].erase(old_path.parent_pointer().back());
  }
  return out;
}

void Config::merge(const json& raw, const std::string& source) {
  json copy = values_;  // all or nothing: a failed merge leaves the config unchanged
  const auto keys_before = user_keys_;
  json values;
  try {
    values = renamed(raw);
  } catch (const Error& e) {
    throw Error(source, e.field(), e.message());
  }
  try {
    merge_into(copy, schema_, values, "", source, false);
  } catch (...) {
    user_keys_ = keys_before;
    throw;
  }
  values_ = std::move(copy);
}

void Config::apply_preset(const json& values, const std::string& source) {
  json copy = values_;
  merge_into(copy, schema_, values, "", source, true);
  values_ = std::move(copy);
}

void Config::merge_file(const std::string& path) { merge(read_json_file(path), path); }

void Config::set(const std::string& assignment) {
  const size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw Error("--set", assignment, "expected key=value, for example maze.view_length=5");
  const std::string key = assignment.substr(0, eq);
  const std::string text = assignment.substr(eq + 1);
  // Keys and values become JSON strings, written to config.json and quoted in messages: they
  // must be UTF-8 (found by fuzz_config: an invalid byte made a later dump() throw).
  try {
    (void)json(assignment).dump();
  } catch (const json::type_error&) {
    throw Error("--set", "",
                "not valid UTF-8 text: " +
                    json(assignment).dump(-1, ' ', true, json::error_handler_t::replace));
  }
  // Text nested too deep to hold is refused as in a config file; other text that is not JSON (a
  // bare word, a number beyond double's range) is a string.
  check_json_depth(text, "--set", key);
  json value = parse_json_or_discarded(text);
  if (value.is_discarded()) value = text;
  json nested = value;
  const auto parts = split_dots(key);
  for (auto it = parts.rbegin(); it != parts.rend(); ++it) {
    if (it->empty()) throw Error("--set", key, "empty part in a dotted key");
    nested = json{{*it, nested}};
  }
  merge(nested, "--set");
}

bool Config::user_set(const std::string& key) const { return user_keys_.count(key) > 0; }

const json& Config::at(const std::string& key) const {
  const json* node = &values_;
  for (const auto& part : split_dots(key)) {
    if (!node->is_object() || !node->contains(part))
      throw Error("", key, "unknown key (did you mean '" + nearest_key(key) + "'?)");
    node = &node->at(part);
  }
  return *node;
}

}  // namespace itorl::core
