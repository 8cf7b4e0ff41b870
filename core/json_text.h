#pragma once
// Reading JSON text: the one parser for every file and option itorl reads (configs, --set, study
// files, policy folders, run folders, report inputs, a demo file's attributes, plug-in
// metadata). It refuses, with the usual one-line error, text the JSON library would accept but the
// rest of itorl cannot hold: nesting deeper than kMaxJsonDepth. nlohmann's parser and destructor
// are iterative, but copying, comparing and printing a value recurse once per level, so a config
// of 100 000 nested brackets overflowed the stack (SIGSEGV) on its first copy.

#include <string>

#include <nlohmann/json.hpp>

namespace itorl::core {

/// The deepest nesting of arrays and objects itorl reads. Its own files nest at most 5 deep (a
/// study's runs → a run → its config → suite → options); 100 levels recurse in well under 1 MB.
inline constexpr int kMaxJsonDepth = 100;

/// Parses `text`, read from `file` (a path, or "--set"; `field` names the key or HDF5 attribute
/// when the text is one value of a larger file). Throws core::Error(file, field, ...) for a
/// syntax error (with its line and column), a bracket nested deeper than kMaxJsonDepth (with its
/// line and column), or a number beyond double's range.
nlohmann::json parse_json(const std::string& text, const std::string& file,
                          const std::string& field = "");

/// Throws parse_json's error when `text` nests deeper than kMaxJsonDepth; else does nothing (for
/// a reader that takes text that is not JSON as a string, but must not take that).
void check_json_depth(const std::string& text, const std::string& file,
                      const std::string& field = "");

/// Reads the file at `path` and parses it as parse_json does; an Error names the file when it
/// cannot be read.
nlohmann::json read_json_file(const std::string& path);

/// Parses `text` as parse_json does, but returns a discarded value (is_discarded()) where
/// parse_json would throw: for readers that treat a damaged file as absent.
nlohmann::json parse_json_or_discarded(const std::string& text);

}  // namespace itorl::core
