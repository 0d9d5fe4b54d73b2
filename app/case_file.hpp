#pragma once
/// \file case_file.hpp
/// TOML case files: reading with validation (file, line, key, value, range), `--set`
/// overrides, the resolved case, and the key reference printed by `lamiflow help case`.
#include <stdexcept>
#include <string>
#include <vector>

#include "core/case.hpp"

namespace lamiflow::app {

/// Bad case input: the message names file, line, key, value and the admissible range.
class CaseError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Reads `path`, applies `sets` ("key.path=value", TOML syntax for the value; a bare word is
/// a string) and validates every key. Throws CaseError.
Case read_case(const std::string& path, const std::vector<std::string>& sets = {});

/// Parses a case from a string (tests); `name` is used in messages.
Case parse_case(const std::string& text, const std::string& name, const std::vector<std::string>& sets = {});

/// The resolved case (every key with its value, defaults filled in) as TOML text.
std::string resolved_toml(Case c);

/// Every key with its default, unit, range and meaning (Markdown table per section).
std::string case_reference();

}  // namespace lamiflow::app
