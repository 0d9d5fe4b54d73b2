#pragma once
/// \file csv_table.hpp
/// Measured data tables for the characterization tools (rheology, tensile, track): CSV with a
/// header row, optional metadata comment lines `# key = value`, errors naming file and line.
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace lamiflow::characterize {

/// Bad measured data (file, row or frame named in the message); exit code 2.
class DataError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A numeric CSV table. Lines starting with '#' are comments; `# key = value` (or
/// `# key: value`) comments before the header are metadata. The first other line is the
/// header: column names, trimmed, lower case, a trailing unit in parentheses or brackets
/// dropped ("Force (N)" -> "force"). Every other non-empty line is a row of numbers.
struct CsvTable {
  std::string path;
  std::vector<std::string> columns;
  std::vector<std::vector<double>> values;  ///< values[column][row]
  std::vector<long> line;                   ///< 1-based source line of each row
  std::map<std::string, std::string> meta;  ///< metadata, keys lower case

  std::size_t rows() const { return line.size(); }
  bool has(const std::string& column) const;
  /// The column's values; DataError naming the file, the missing column and those present.
  const std::vector<double>& column(const std::string& name) const;
  /// "FILE, line L" for row i.
  std::string where(std::size_t row) const;
  /// Metadata value as a number (std::nullopt if absent; DataError if not a number).
  std::optional<double> meta_number(const std::string& key) const;
};

/// Plausibility of a column that must not be negative (a force in its loading direction):
/// DataError naming the file, the column, how many rows and which lines (ranges) are below
/// -2 % of the column's largest magnitude (smaller negatives are noise about zero), the most
/// negative value and `why` (what the sign means).
void check_not_negative(const CsvTable& tb, const std::string& column, const std::string& unit, const std::string& why);

/// Reads a CSV file. DataError on a missing file, no header, a row with the wrong number of
/// fields or a field that is not a number (naming file, line and column), or no rows.
CsvTable read_csv(const std::string& path);

/// Parses CSV text (tests); `name` stands for the file in messages.
CsvTable parse_csv(const std::string& text, const std::string& name);

/// Numbers separated by commas or whitespace ("0.2,1" or "0.2 1"); std::invalid_argument
/// naming `what` when a token is not a number.
std::vector<double> parse_number_list(const std::string& text, const std::string& what);

}  // namespace lamiflow::characterize
