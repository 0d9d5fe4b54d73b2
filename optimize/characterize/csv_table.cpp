#include "optimize/characterize/csv_table.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <fmt/ranges.h>

namespace lamiflow::characterize {

namespace {

std::string trim(const std::string& s) {
  std::size_t a = 0, b = s.size();
  while (a < b && std::isspace(static_cast<unsigned char>(s[a]))) ++a;
  while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1]))) --b;
  return s.substr(a, b - a);
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::vector<std::string> split(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::string cur;
  for (const char c : line) {
    if (c == sep) {
      out.push_back(trim(cur));
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(trim(cur));
  return out;
}

/// "Force (N)" -> "force", "time [s]" -> "time".
std::string column_name(const std::string& raw) {
  std::string s = trim(raw);
  if (s.size() >= 2 && s.front() == '"' && s.back() == '"') s = s.substr(1, s.size() - 2);
  const auto p = s.find_first_of("([");
  if (p != std::string::npos && p > 0) s = trim(s.substr(0, p));
  return lower(s);
}

bool parse_double(const std::string& s, double& v) {
  if (s.empty()) return false;
  const char* b = s.data();
  const char* e = s.data() + s.size();
  if (*b == '+') ++b;
  const auto r = std::from_chars(b, e, v);
  return r.ec == std::errc() && r.ptr == e;
}

/// A binary file (an image, a spreadsheet, a damaged copy) is named as such, not quoted.
void check_text(const std::string& text, const std::string& name) {
  for (std::size_t i = 0; i < text.size(); ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c == 0 || (c < 0x20 && c != '\t' && c != '\n' && c != '\r' && c != '\f' && c != '\v') || c == 0x7f) {
      const long line = 1 + static_cast<long>(std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(i), '\n'));
      throw DataError(fmt::format("{}, line {}: not a text (CSV) file: control byte 0x{:02x} at byte {} (a binary or damaged file)", name,
                                  line, c, i));
    }
  }
}

}  // namespace

bool CsvTable::has(const std::string& c) const {
  return std::find(columns.begin(), columns.end(), lower(c)) != columns.end();
}

const std::vector<double>& CsvTable::column(const std::string& name) const {
  const auto it = std::find(columns.begin(), columns.end(), lower(name));
  if (it == columns.end()) {
    std::string present;
    for (const auto& c : columns) present += (present.empty() ? "" : ", ") + c;
    throw DataError(fmt::format("{}: missing column '{}' (the header has: {})", path, name, present));
  }
  return values[static_cast<std::size_t>(it - columns.begin())];
}

std::string CsvTable::where(std::size_t row) const {
  return row < line.size() ? fmt::format("{}, line {}", path, line[row]) : path;
}

void check_not_negative(const CsvTable& tb, const std::string& column, const std::string& unit, const std::string& why) {
  const std::vector<double>& v = tb.column(column);
  double peak = 0.0;
  for (double x : v) peak = std::max(peak, std::abs(x));
  const double tol = 0.02 * peak;
  std::vector<std::size_t> bad;
  std::size_t worst = 0;
  for (std::size_t i = 0; i < v.size(); ++i)
    if (v[i] < -tol) {
      if (bad.empty() || v[i] < v[worst]) worst = i;
      bad.push_back(i);
    }
  if (bad.empty()) return;
  // Lines as ranges of consecutive rows ("5-120, 130"), at most 5 of them.
  std::vector<std::string> ranges;
  for (std::size_t k = 0; k < bad.size() && ranges.size() < 5;) {
    std::size_t j = k;
    while (j + 1 < bad.size() && bad[j + 1] == bad[j] + 1) ++j;
    ranges.push_back(j == k ? fmt::format("{}", tb.line[bad[k]]) : fmt::format("{}-{}", tb.line[bad[k]], tb.line[bad[j]]));
    k = j + 1;
  }
  throw DataError(fmt::format("{}: column '{}' is negative in {} of {} rows (lines {}{}; the most negative {:g} {} at line {}): {}",
                              tb.path, column, bad.size(), v.size(), fmt::join(ranges, ", "),
                              ranges.size() == 5 ? ", ..." : "", v[worst], unit, tb.line[worst], why));
}

std::optional<double> CsvTable::meta_number(const std::string& key) const {
  const auto it = meta.find(lower(key));
  if (it == meta.end()) return std::nullopt;
  double v = 0.0;
  std::string s = it->second;
  // Allow a trailing unit: "9.5 mm".
  const auto sp = s.find_first_of(" \t");
  if (sp != std::string::npos) s = s.substr(0, sp);
  if (!parse_double(s, v) || !std::isfinite(v))
    throw DataError(fmt::format("{}: metadata '{} = {}' is not a number", path, key, it->second));
  return v;
}

CsvTable parse_csv(const std::string& text, const std::string& name) {
  check_text(text, name);
  CsvTable t;
  t.path = name;
  std::istringstream in(text);
  std::string raw;
  long ln = 0;
  bool header = false;
  char sep = ',';
  while (std::getline(in, raw)) {
    ++ln;
    if (!raw.empty() && raw.back() == '\r') raw.pop_back();
    const std::string s = trim(raw);
    if (s.empty()) continue;
    if (s[0] == '#') {
      if (header) continue;
      const std::string body = s.substr(1);
      const auto eq = body.find_first_of("=:");
      if (eq != std::string::npos) {
        const std::string key = lower(trim(body.substr(0, eq)));
        if (!key.empty() && key.find(' ') == std::string::npos) t.meta[key] = trim(body.substr(eq + 1));
      }
      continue;
    }
    if (!header) {
      if (s.find(',') == std::string::npos && s.find(';') != std::string::npos) sep = ';';
      for (const auto& c : split(s, sep)) t.columns.push_back(column_name(c));
      for (std::size_t i = 0; i < t.columns.size(); ++i) {
        if (t.columns[i].empty())
          throw DataError(fmt::format("{}, line {}: header column {} has no name", name, ln, i + 1));
        double dummy = 0.0;
        if (parse_double(t.columns[i], dummy))
          throw DataError(fmt::format("{}, line {}: the first line is numbers, not a header with column names", name, ln));
      }
      t.values.assign(t.columns.size(), {});
      header = true;
      continue;
    }
    const auto f = split(s, sep);
    if (f.size() != t.columns.size())
      throw DataError(fmt::format("{}, line {}: {} fields, the header has {} columns", name, ln, f.size(), t.columns.size()));
    for (std::size_t c = 0; c < f.size(); ++c) {
      double v = 0.0;
      if (!parse_double(f[c], v) || !std::isfinite(v))
        throw DataError(fmt::format("{}, line {}, column '{}': '{}' is not a finite number", name, ln, t.columns[c], f[c]));
      t.values[c].push_back(v);
    }
    t.line.push_back(ln);
  }
  if (!header) throw DataError(fmt::format("{}: no header line (column names) found", name));
  if (t.rows() == 0) throw DataError(fmt::format("{}: header but no data rows", name));
  return t;
}

CsvTable read_csv(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw DataError(fmt::format("{}: cannot open the file", path));
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  check_text(text, path);
  // A file cut short (an interrupted copy or download) most often ends inside a row, whose last
  // number is then a different number: a file must end with a line break.
  if (!text.empty() && text.back() != '\n') {
    const long line = 1 + static_cast<long>(std::count(text.begin(), text.end(), '\n'));
    const auto start = text.find_last_of('\n');
    std::string last = text.substr(start == std::string::npos ? 0 : start + 1);
    if (last.size() > 60) last = last.substr(0, 60) + "...";
    throw DataError(fmt::format("{}, line {}: the file ends inside a line ('{}', no line break after it): it looks cut short; "
                                "if it is complete, end its last line with a line break",
                                path, line, last));
  }
  return parse_csv(text, path);
}

std::vector<double> parse_number_list(const std::string& text, const std::string& what) {
  std::vector<double> out;
  std::string cur;
  const auto flush = [&] {
    if (cur.empty()) return;
    double v = 0.0;
    if (!parse_double(cur, v) || !std::isfinite(v))
      throw std::invalid_argument(fmt::format("{}: '{}' is not a number (in \"{}\")", what, cur, text));
    out.push_back(v);
    cur.clear();
  };
  for (const char c : text) {
    if (c == ',' || std::isspace(static_cast<unsigned char>(c))) flush();
    else cur += c;
  }
  flush();
  return out;
}

}  // namespace lamiflow::characterize
