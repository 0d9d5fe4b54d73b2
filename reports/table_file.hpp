#pragma once
/// \file table_file.hpp
/// A study's summary table as HDF5 (optimize/README.md "Design of experiments"): one dataset per column
/// under /summary (float64 for numbers, variable-length UTF-8 strings for text), the column
/// order in the attribute `columns` of /summary, and root attributes (plan, design, ...).
/// HDF5 stays inside reports/ (STYLE.md 1).
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace lamiflow::reports {

struct TableColumn {
  std::string name;
  std::vector<double> numbers;      ///< used when text is empty
  std::vector<std::string> text;
  std::string unit, doc;            ///< attributes of the dataset
};

/// Writes (replaces) `path`. Every column has the same number of rows. Throws std::runtime_error.
void write_table_h5(const std::string& path, const std::vector<TableColumn>& columns,
                    const std::map<std::string, std::string>& attributes);

/// Reads a numeric column back (tests, scripts); throws when it is missing.
std::vector<double> read_table_column(const std::string& path, const std::string& name);

}  // namespace lamiflow::reports
