#include "app/case_file.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <optional>
#include <sstream>

#include <fmt/format.h>
#include <toml++/toml.h>

namespace lamiflow::app {
namespace {

std::string range_text(const Key& k) {
  if (!k.choices.empty()) {
    std::string s = "one of ";
    for (std::size_t i = 0; i < k.choices.size(); ++i) s += (i ? ", \"" : "\"") + k.choices[i] + "\"";
    return s;
  }
  // Every number is finite: an infinite bound is open.
  const bool lo = std::isfinite(k.min), hi = std::isfinite(k.max);
  if (!lo && !hi) return "any finite number";
  return fmt::format("{}{}, {}{}", k.min_open || !lo ? "(" : "[", lo ? fmt::format("{:g}", k.min) : "-inf",
                     hi ? fmt::format("{:g}", k.max) : "inf", k.max_open || !hi ? ")" : "]");
}

bool in_range(const Key& k, double v) {
  if (!std::isfinite(v)) return false;  // inf and nan: no key takes them
  if (k.min_open ? !(v > k.min) : !(v >= k.min)) return false;
  if (k.max_open ? !(v < k.max) : !(v <= k.max)) return false;
  return true;
}

// ------------------------------------------------------------------------------------------
// Reader
// ------------------------------------------------------------------------------------------
class Reader final : public Visitor {
 public:
  Reader(toml::table& root, std::string file) : m_file(std::move(file)) { m_stack.push_back({&root, "", {}}); }

  void value(const Key& k, double& v) override {
    if (auto* n = find(k)) {
      if (auto x = n->value<double>()) v = *x;
      else type_error(k, *n, "a number");
      check_range(k, v, *n);
    }
  }
  void value(const Key& k, long& v) override {
    if (auto* n = find(k)) {
      if (n->is_integer()) v = static_cast<long>(n->as_integer()->get());
      else type_error(k, *n, "an integer");
      check_range(k, static_cast<double>(v), *n);
    }
  }
  void value(const Key& k, bool& v) override {
    if (auto* n = find(k)) {
      if (n->is_boolean()) v = n->as_boolean()->get();
      else type_error(k, *n, "true or false");
    }
  }
  void value(const Key& k, std::string& v) override {
    if (auto* n = find(k)) {
      if (n->is_string()) v = n->as_string()->get();
      else type_error(k, *n, "a string");
      if (!k.choices.empty() && std::find(k.choices.begin(), k.choices.end(), v) == k.choices.end())
        error(*n, fmt::format("{} = \"{}\" is not admissible: {}", path(k), v, range_text(k)));
    }
  }
  void value(const Key& k, std::vector<double>& v) override {
    if (auto* n = find(k)) {
      auto* arr = n->as_array();
      if (!arr) type_error(k, *n, "an array of numbers");
      v.clear();
      for (auto& e : *arr) {
        auto x = e.value<double>();
        if (!x) type_error(k, e, "an array of numbers");
        check_range(k, *x, e);
        v.push_back(*x);
      }
      check_len(k, v.size(), *n);
    }
  }
  void value(const Key& k, std::vector<std::string>& v) override {
    if (auto* n = find(k)) {
      auto* arr = n->as_array();
      if (!arr) type_error(k, *n, "an array of strings");
      v.clear();
      for (auto& e : *arr) {
        if (!e.is_string()) type_error(k, e, "an array of strings");
        const std::string s = e.as_string()->get();
        if (!k.choices.empty() && std::find(k.choices.begin(), k.choices.end(), s) == k.choices.end())
          error(e, fmt::format("{} contains \"{}\", which is not admissible: {}", path(k), s, range_text(k)));
        v.push_back(s);
      }
      check_len(k, v.size(), *n);
    }
  }
  void value(const Key& k, std::vector<std::vector<double>>& v) override {
    if (auto* n = find(k)) {
      auto* arr = n->as_array();
      if (!arr) type_error(k, *n, "an array of arrays of numbers");
      v.clear();
      for (auto& row : *arr) {
        auto* r = row.as_array();
        if (!r) type_error(k, row, "an array of arrays of numbers");
        std::vector<double> vals;
        for (auto& e : *r) {
          auto x = e.value<double>();
          if (!x) type_error(k, e, "an array of arrays of numbers");
          check_range(k, *x, e);
          vals.push_back(*x);
        }
        v.push_back(std::move(vals));
      }
      check_len(k, v.size(), *n);
    }
  }
  void begin_section(const char* name, const char*) override { push_table(name); }
  void end_section() override { pop_table(); }
  std::size_t begin_array(const char* name, const char*, std::size_t) override {
    m_array_name = name;
    toml::table* t = top();
    mark(name);
    toml::node* n = t->get(name);
    if (!n) {
      m_array = nullptr;
      return 0;
    }
    m_array = n->as_array();
    if (m_array && m_array->empty()) return 0;
    if (!m_array || !m_array->is_array_of_tables())
      error(*n, fmt::format("{} must be an array of tables ([[{}]] entries)", prefix() + name, name));
    return m_array->size();
  }
  void begin_item(std::size_t i) override {
    m_stack.push_back({m_array->get(i)->as_table(), prefix() + fmt::format("{}[{}].", m_array_name, i), {}});
  }
  void end_item() override { pop_table(); }
  void end_array() override {}
  std::vector<std::string> begin_map(const char* name, const char*, const std::vector<std::string>& current) override {
    push_table(name);
    std::vector<std::string> names;
    for (auto& [k, n] : *top()) {
      if (!n.is_table())
        error(n, fmt::format("{}{} must be a table [{}.{}]", prefix(), k.str(), name, k.str()));
      names.emplace_back(k.str());
    }
    if (names.empty()) names = current;
    return names;
  }
  void begin_entry(const std::string& entry) override { push_table(entry.c_str()); }
  void end_entry() override { pop_table(); }
  void end_map() override { pop_table(); }
  void fail(const std::string& key, const std::string& message) override {
    throw CaseError(fmt::format("{}: {}: {}", m_file, key, message));
  }
  void finish() { check_unknown(m_stack.front()); }

 private:
  struct Frame {
    toml::table* table;
    std::string prefix;
    std::vector<std::string> seen;
  };
  toml::table* top() { return m_stack.back().table; }
  std::string prefix() const { return m_stack.back().prefix; }
  std::string path(const Key& k) const { return prefix() + k.name; }
  void mark(const std::string& name) { m_stack.back().seen.push_back(name); }
  toml::node* find(const Key& k) {
    mark(k.name);
    toml::node* n = top() ? top()->get(k.name) : nullptr;
    if (!n && k.required)
      throw CaseError(fmt::format("{}: required key {} is missing ({}; unit {})", m_file, path(k), k.doc, k.unit));
    return n;
  }
  void push_table(const char* name) {
    mark(name);
    toml::table* t = top();
    toml::node* n = t ? t->get(name) : nullptr;
    if (n && !n->is_table()) error(*n, fmt::format("{}{} must be a table", prefix(), name));
    if (!n) {
      t->insert(name, toml::table{});
      n = t->get(name);
    }
    m_stack.push_back({n->as_table(), prefix() + name + ".", {}});
  }
  void pop_table() {
    check_unknown(m_stack.back());
    m_stack.pop_back();
  }
  void check_unknown(const Frame& f) {
    for (auto& [k, n] : *f.table) {
      if (std::find(f.seen.begin(), f.seen.end(), std::string(k.str())) == f.seen.end()) {
        std::string known;
        for (const auto& s : f.seen) known += (known.empty() ? "" : ", ") + s;
        error(n, fmt::format("unknown key {}{} (known here: {}; see `lamiflow help case`)", f.prefix, k.str(), known));
      }
    }
  }
  [[noreturn]] void error(const toml::node& n, const std::string& msg) const {
    const auto& src = n.source();
    if (src.begin.line > 0) throw CaseError(fmt::format("{}:{}: {}", m_file, src.begin.line, msg));
    throw CaseError(fmt::format("{} (from --set): {}", m_file, msg));
  }
  [[noreturn]] void type_error(const Key& k, const toml::node& n, const char* what) const {
    std::ostringstream os;
    n.visit([&](const auto& x) { os << x; });
    error(n, fmt::format("{} = {} must be {} ({})", path(k), os.str(), what, k.doc));
  }
  void check_range(const Key& k, double v, const toml::node& n) const {
    if (!in_range(k, v))
      error(n, fmt::format("{} = {:g} {} is not admissible: range {} ({})", path(k), v, k.unit, range_text(k), k.doc));
  }
  void check_len(const Key& k, std::size_t len, const toml::node& n) const {
    if (len < k.min_len || len > k.max_len)
      error(n, fmt::format("{} has {} entries; it needs {} ({})", path(k), len,
                           k.min_len == k.max_len ? fmt::format("exactly {}", k.min_len)
                                                  : fmt::format("{} to {}", k.min_len, k.max_len == static_cast<std::size_t>(-1) ? std::string("any number") : std::to_string(k.max_len)),
                           k.doc));
  }

  std::string m_file;
  std::vector<Frame> m_stack;
  toml::array* m_array = nullptr;
  std::string m_array_name;
};

// ------------------------------------------------------------------------------------------
// Writer (resolved case)
// ------------------------------------------------------------------------------------------
class Writer final : public Visitor {
 public:
  Writer() { m_stack.push_back(&m_root); }
  void value(const Key& k, double& v) override { top()->insert_or_assign(k.name, v); }
  void value(const Key& k, long& v) override { top()->insert_or_assign(k.name, static_cast<int64_t>(v)); }
  void value(const Key& k, bool& v) override { top()->insert_or_assign(k.name, v); }
  void value(const Key& k, std::string& v) override { top()->insert_or_assign(k.name, v); }
  void value(const Key& k, std::vector<double>& v) override {
    toml::array a;
    for (double x : v) a.push_back(x);
    top()->insert_or_assign(k.name, std::move(a));
  }
  void value(const Key& k, std::vector<std::string>& v) override {
    toml::array a;
    for (const auto& x : v) a.push_back(x);
    top()->insert_or_assign(k.name, std::move(a));
  }
  void value(const Key& k, std::vector<std::vector<double>>& v) override {
    toml::array a;
    for (const auto& r : v) {
      toml::array row;
      for (double x : r) row.push_back(x);
      a.push_back(std::move(row));
    }
    top()->insert_or_assign(k.name, std::move(a));
  }
  void begin_section(const char* name, const char*) override { push(name); }
  void end_section() override { m_stack.pop_back(); }
  std::size_t begin_array(const char* name, const char*, std::size_t current) override {
    top()->insert_or_assign(name, toml::array{});
    m_array = top()->get(name)->as_array();
    return current;
  }
  void begin_item(std::size_t) override {
    m_array->push_back(toml::table{});
    m_stack.push_back(m_array->back().as_table());
  }
  void end_item() override { m_stack.pop_back(); }
  void end_array() override {}
  std::vector<std::string> begin_map(const char* name, const char*, const std::vector<std::string>& current) override {
    push(name);
    return current;
  }
  void begin_entry(const std::string& e) override { push(e.c_str()); }
  void end_entry() override { m_stack.pop_back(); }
  void end_map() override { m_stack.pop_back(); }
  void fail(const std::string&, const std::string&) override {}
  std::string text() const {
    std::ostringstream os;
    os << "# resolved case: every key with its value (defaults filled in)\n" << m_root << "\n";
    return os.str();
  }

 private:
  toml::table* top() { return m_stack.back(); }
  void push(const char* name) {
    top()->insert_or_assign(name, toml::table{});
    m_stack.push_back(top()->get(name)->as_table());
  }
  toml::table m_root;
  std::vector<toml::table*> m_stack;
  toml::array* m_array = nullptr;
};

// ------------------------------------------------------------------------------------------
// Help printer
// ------------------------------------------------------------------------------------------
class Help final : public Visitor {
 public:
  bool all_branches() const override { return true; }
  void value(const Key& k, double& v) override { row(k, fmt::format("{:g}", v)); }
  void value(const Key& k, long& v) override { row(k, std::to_string(v)); }
  void value(const Key& k, bool& v) override { row(k, v ? "true" : "false"); }
  void value(const Key& k, std::string& v) override { row(k, k.required ? "(required)" : "\"" + v + "\""); }
  void value(const Key& k, std::vector<double>& v) override {
    std::string s = "[";
    for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + fmt::format("{:g}", v[i]);
    row(k, s + "]");
  }
  void value(const Key& k, std::vector<std::string>& v) override {
    std::string s = "[";
    for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", \"" : "\"") + v[i] + "\"";
    row(k, k.required ? "(required)" : s + "]");
  }
  void value(const Key& k, std::vector<std::vector<double>>&) override { row(k, "[]"); }
  void begin_section(const char* name, const char* doc) override { header(name, doc, false); }
  void end_section() override { m_path.pop_back(); }
  std::size_t begin_array(const char* name, const char* doc, std::size_t) override {
    header(name, doc, true);
    return 1;
  }
  void begin_item(std::size_t) override {}
  void end_item() override {}
  void end_array() override { m_path.pop_back(); }
  std::vector<std::string> begin_map(const char* name, const char* doc, const std::vector<std::string>&) override {
    m_path.push_back(name);
    return {"<name>"};
  }
  void begin_entry(const std::string& e) override {
    m_path.push_back(e);
    header_current(fmt::format("Materials by name, referenced by [[layers]]."), false);
  }
  void end_entry() override { m_path.pop_back(); }
  void end_map() override { m_path.pop_back(); }
  void fail(const std::string&, const std::string&) override {}
  std::string text() const { return m_out.str(); }

 private:
  void header(const char* name, const char* doc, bool array) {
    m_path.push_back(name);
    header_current(doc, array);
  }
  void header_current(const std::string& doc, bool array) {
    std::string p;
    for (const auto& s : m_path) p += (p.empty() ? "" : ".") + s;
    m_out << "\n### " << (array ? "[[" : "[") << p << (array ? "]]" : "]") << "\n\n" << doc << "\n\n"
          << "| key | default | unit | admissible | meaning |\n|---|---|---|---|---|\n";
  }
  void row(const Key& k, const std::string& def) {
    m_out << "| `" << k.name << "` | " << def << " | " << k.unit << " | " << range_text(k) << " | " << k.doc << " |\n";
  }
  std::vector<std::string> m_path;
  std::ostringstream m_out;
};

/// The index of "name[i]" in a --set key: digits only (no sign, no spaces), below 10^9.
std::size_t parse_index(const std::string& text, const std::string& key, const std::string& name) {
  const bool digits = !text.empty() && text.size() <= 9 && std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; });
  if (!digits)
    throw CaseError(fmt::format("--set {}: the index of {}[{}] must be a whole number 0, 1, 2, ... (entries count from 0)", key,
                                name, text));
  return static_cast<std::size_t>(std::stoul(text));
}

/// Applies one "a.b[2].c=value" override to the table.
void apply_set(toml::table& root, const std::string& set, const std::string& file) {
  const auto eq = set.find('=');
  if (eq == std::string::npos || eq == 0)
    throw CaseError(fmt::format("{}: --set \"{}\" must look like key.path=value", file, set));
  const std::string key = set.substr(0, eq), text = set.substr(eq + 1);
  // Parse the value as TOML; a bare word is taken as a string.
  toml::table tmp;
  try {
    tmp = toml::parse("v = " + text);
  } catch (const toml::parse_error&) {
    tmp = toml::table{};
    tmp.insert("v", text);
  }
  toml::node* val = tmp.get("v");
  // Walk the path.
  std::vector<std::string> parts;
  {
    std::string cur;
    for (char ch : key) {
      if (ch == '.') {
        parts.push_back(cur);
        cur.clear();
      } else {
        cur += ch;
      }
    }
    parts.push_back(cur);
  }
  toml::table* t = &root;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    std::string name = parts[i];
    std::optional<std::size_t> index;
    const auto br = name.find('[');
    if (br != std::string::npos) {
      const auto close = name.find(']', br);
      if (close == std::string::npos)
        throw CaseError(fmt::format("--set {}: missing ']' in \"{}\"", key, name));
      index = parse_index(name.substr(br + 1, close - br - 1), key, name.substr(0, br));
      name = name.substr(0, br);
    }
    const bool last = i + 1 == parts.size();
    if (last && !index) {
      t->insert_or_assign(name, *val);
      return;
    }
    if (index) {
      toml::node* n = t->get(name);
      toml::array* a = n ? n->as_array() : nullptr;
      if (!a || *index >= a->size())
        throw CaseError(fmt::format("--set {}: {} has no entry [{}] in {} ({})", key, name, *index, file,
                                    !a || a->empty() ? std::string("it has none")
                                                     : fmt::format("it has {}: [0] to [{}]", a->size(), a->size() - 1)));
      toml::node* item = a->get(*index);
      if (last) {
        a->replace(a->begin() + static_cast<std::ptrdiff_t>(*index), *val);
        return;
      }
      if (!item->is_table()) throw CaseError(fmt::format("--set {}: {}[{}] is not a table", key, name, *index));
      t = item->as_table();
    } else {
      toml::node* n = t->get(name);
      if (!n) {
        t->insert(name, toml::table{});
        n = t->get(name);
      }
      if (!n->is_table()) throw CaseError(fmt::format("--set {}: {} is not a table", key, name));
      t = n->as_table();
    }
  }
}

Case from_table(toml::table& tbl, const std::string& name, const std::vector<std::string>& sets) {
  for (const auto& s : sets) apply_set(tbl, s, name);
  Case c;
  Reader r(tbl, name);
  c.visit(r);
  r.finish();
  return c;
}

}  // namespace

Case parse_case(const std::string& text, const std::string& name, const std::vector<std::string>& sets) {
  toml::table tbl;
  try {
    tbl = toml::parse(text, name);
  } catch (const toml::parse_error& e) {
    throw CaseError(fmt::format("{}:{}:{}: malformed TOML: {}", name, e.source().begin.line,
                                e.source().begin.column, e.description()));
  }
  Case c = from_table(tbl, name, sets);
  c.file = name;
  return c;
}

Case read_case(const std::string& path, const std::vector<std::string>& sets) {
  std::ifstream in(path);
  if (!in) throw CaseError(fmt::format("{}: cannot open the case file", path));
  std::stringstream ss;
  ss << in.rdbuf();
  Case c = parse_case(ss.str(), path, sets);
  const auto slash = path.find_last_of('/');
  c.base_dir = slash == std::string::npos ? "." : path.substr(0, slash);
  // Tool files are relative to the case file; the resolved case keeps the joined path.
  for (auto& t : c.tools)
    if (!t.file.empty() && t.file.front() != '/') t.file = c.base_dir + "/" + t.file;
  return c;
}

std::string resolved_toml(Case c) {
  Writer w;
  c.visit(w);
  return w.text();
}

std::string case_reference() {
  Case c;
  c.materials["<name>"] = MaterialSection{};
  c.layers.resize(1);
  c.bcs.resize(1);
  Help h;
  c.visit(h);
  return "Units: mm, s, tonne, N, MPa (viscosity MPa*s). "
         "Tensors in the order 11, 22, 33, 12, 13, 23. Every key can be set from the command "
         "line with --set key.path=value (arrays of tables by index: bc[0].velocity=-0.1).\n" +
         h.text();
}

}  // namespace lamiflow::app
