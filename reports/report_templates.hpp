#pragma once
/// \file report_templates.hpp
/// The report's template files (templates/report/), built into the executable so that
/// `lamiflow report` works wherever the binary is; a folder given at run time replaces them.
#include <string>
#include <string_view>
#include <vector>

namespace lamiflow::reports {

/// Names of the template files: index.html (filled in), then the files copied as they are.
const std::vector<std::string>& template_names();

/// Contents of template `name`: from `dir` when that folder has it (throws std::runtime_error
/// naming the path when it cannot be read), else the built-in copy.
std::string template_text(const std::string& name, const std::string& dir = "");

}  // namespace lamiflow::reports
