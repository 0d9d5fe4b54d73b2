#pragma once
/// \file case_reader.hpp
/// The case-file reader the outer loops are given. Reading TOML case files is the front
/// end's part (app/case_file.hpp: app::read_case); the studies, the characterization tools
/// and the sweeps that run scenes with overrides take the reader as an argument, so that
/// optimize/ does not depend on the app.
#include <functional>
#include <string>
#include <vector>

#include "core/case.hpp"

namespace lamiflow {

/// Reads the case file `path` with `sets` ("key.path=value") applied; throws on bad input
/// with a message that names file, key, value and range.
using CaseReader = std::function<Case(const std::string& path, const std::vector<std::string>& sets)>;

}  // namespace lamiflow
