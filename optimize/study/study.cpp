#include "optimize/study/study.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <toml++/toml.h>

#include "optimize/study/study_mpi.hpp"
#include "optimize/study/study_report.hpp"
#include "optimize/designs.hpp"
#include "optimize/minimize.hpp"
#include "reports/results_file.hpp"
#include "reports/stop_signals.hpp"

extern char** environ;

namespace lamiflow::study {
namespace fs = std::filesystem;
using Json = nlohmann::json;

namespace {

// ------------------------------------------------------------------------------------------
// Plan reading: every key of a table is known, each error names file:line, key, value, range.
// ------------------------------------------------------------------------------------------
class PlanTable {
 public:
  PlanTable(const toml::table* t, std::string file, std::string prefix)
      : m_t(t), m_file(std::move(file)), m_prefix(std::move(prefix)) {}
  [[noreturn]] void fail(const std::string& key, const std::string& msg) const {
    const toml::node* n = m_t ? m_t->get(key) : nullptr;
    const int line = n ? static_cast<int>(n->source().begin.line) : (m_t ? static_cast<int>(m_t->source().begin.line) : 0);
    throw PlanError(line > 0 ? fmt::format("{}:{}: {}{}: {}", m_file, line, m_prefix, key, msg)
                             : fmt::format("{}: {}{}: {}", m_file, m_prefix, key, msg));
  }
  const toml::node* node(const std::string& key) {
    m_seen.insert(key);
    return m_t ? m_t->get(key) : nullptr;
  }
  std::string text(const std::string& key) const {
    const toml::node* n = m_t ? m_t->get(key) : nullptr;
    if (!n) return "";
    std::ostringstream os;
    n->visit([&](const auto& x) { os << x; });
    return os.str();
  }
  double number(const std::string& key, double def, double lo, double hi, const char* unit = "") {
    const toml::node* n = node(key);
    if (!n) return def;
    const auto v = n->value<double>();
    if (!v) fail(key, fmt::format("= {} must be a number", text(key)));
    if (!(*v >= lo && *v <= hi))
      fail(key, fmt::format("= {:g}{}{} is not admissible: range [{:g}, {:g}]", *v, *unit ? " " : "", unit, lo, hi));
    return *v;
  }
  long integer(const std::string& key, long def, long lo, long hi) {
    const toml::node* n = node(key);
    if (!n) return def;
    if (!n->is_integer()) fail(key, fmt::format("= {} must be an integer", text(key)));
    const long v = static_cast<long>(n->as_integer()->get());
    if (v < lo || v > hi) fail(key, fmt::format("= {} is not admissible: range [{}, {}]", v, lo, hi));
    return v;
  }
  bool boolean(const std::string& key, bool def) {
    const toml::node* n = node(key);
    if (!n) return def;
    if (!n->is_boolean()) fail(key, fmt::format("= {} must be true or false", text(key)));
    return n->as_boolean()->get();
  }
  std::string string(const std::string& key, const std::string& def, const std::vector<std::string>& choices = {}) {
    const toml::node* n = node(key);
    if (!n) return def;
    if (!n->is_string()) fail(key, fmt::format("= {} must be a string", text(key)));
    std::string v = n->as_string()->get();
    if (!choices.empty() && std::find(choices.begin(), choices.end(), v) == choices.end()) {
      std::string all;
      for (const auto& c : choices) all += (all.empty() ? "\"" : ", \"") + c + "\"";
      fail(key, fmt::format("= \"{}\" is not admissible: one of {}", v, all));
    }
    return v;
  }
  std::vector<std::string> strings(const std::string& key) {
    const toml::node* n = node(key);
    std::vector<std::string> out;
    if (!n) return out;
    const toml::array* a = n->as_array();
    if (!a) fail(key, fmt::format("= {} must be an array of strings", text(key)));
    for (const auto& e : *a) {
      if (!e.is_string()) fail(key, fmt::format("= {} must be an array of strings", text(key)));
      out.push_back(e.as_string()->get());
    }
    return out;
  }
  std::vector<double> numbers(const std::string& key) {
    const toml::node* n = node(key);
    std::vector<double> out;
    if (!n) return out;
    const toml::array* a = n->as_array();
    if (!a) fail(key, fmt::format("= {} must be an array of numbers", text(key)));
    for (const auto& e : *a) {
      const auto v = e.value<double>();
      if (!v) fail(key, fmt::format("= {} must be an array of numbers", text(key)));
      out.push_back(*v);
    }
    return out;
  }
  /// Levels: numbers or strings, as --set values.
  std::vector<std::string> levels(const std::string& key, bool& numeric) {
    const toml::node* n = node(key);
    std::vector<std::string> out;
    numeric = true;
    if (!n) return out;
    const toml::array* a = n->as_array();
    if (!a) fail(key, fmt::format("= {} must be an array of levels (numbers or strings)", text(key)));
    for (const auto& e : *a) {
      if (const auto v = e.value<double>()) {
        out.push_back(set_value(*v));
      } else if (e.is_string()) {
        numeric = false;
        out.push_back("\"" + e.as_string()->get() + "\"");
      } else if (e.is_boolean()) {
        numeric = false;
        out.push_back(e.as_boolean()->get() ? "true" : "false");
      } else {
        fail(key, fmt::format("= {}: levels must be numbers, strings or booleans", text(key)));
      }
    }
    return out;
  }
  const toml::table* table() const { return m_t; }
  int line() const { return m_t ? static_cast<int>(m_t->source().begin.line) : 0; }
  const std::string& prefix() const { return m_prefix; }
  void check_unknown(const std::vector<std::string>& sub_tables = {}) const {
    if (!m_t) return;
    for (const auto& [k, n] : *m_t) {
      const std::string key(k.str());
      if (m_seen.count(key) || std::find(sub_tables.begin(), sub_tables.end(), key) != sub_tables.end()) continue;
      std::string known;
      for (const auto& s : m_seen) known += (known.empty() ? "" : ", ") + s;
      fail(key, fmt::format("unknown key (known here: {}; optimize/README.md \"Plan keys\" lists them)", known));
    }
  }

 private:
  const toml::table* m_t;
  std::string m_file, m_prefix;
  std::set<std::string> m_seen;
};

std::string join(const std::vector<std::string>& v, const std::string& sep) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? sep : "") + v[i];
  return s;
}

std::vector<std::string> metric_names(const reports::Thresholds& t) {
  std::vector<std::string> names;
  for (const auto& m : reports::metric_catalog(t)) names.push_back(m.name);
  return names;
}

void check_metric(PlanTable& t, const std::string& key, const std::string& name, const reports::Thresholds& th) {
  const auto names = metric_names(th);
  if (std::find(names.begin(), names.end(), name) == names.end())
    t.fail(key, fmt::format("= \"{}\" is not a metric: one of {}", name, join(names, ", ")));
}

/// The case reader's message without its leading "file: " or "file (from --set): ".
std::string case_message(const std::string& what) { return what; }

/// Tries `key=value` on the base case: a key the case does not have, or a value outside its
/// admissible range, is a plan error naming the plan's key and the case's reason.
void try_key(const CaseReader& read_case, const StudyPlan& p, PlanTable& t, const std::string& plan_key, const std::string& key,
             const std::string& value) {
  std::vector<std::string> sets = p.sets;
  sets.insert(sets.end(), p.coarse_sets.begin(), p.coarse_sets.end());
  sets.push_back(key + "=" + value);
  try {
    (void)read_case(p.case_file, sets);
  } catch (const std::exception& e) {
    t.fail(plan_key, fmt::format("= \"{}\" with value {} is not admissible for the case {}: {}", key, value,
                                 p.case_file, case_message(e.what())));
  }
}

StudyVariable read_variable(const CaseReader& read_case, StudyPlan& p, PlanTable& t, bool doe) {
  StudyVariable v;
  v.key = t.string("key", "");
  if (v.key.empty()) t.fail("key", "is required: the case key to vary, as for --set (e.g. \"charges[0].length\")");
  const bool has_lo = t.table()->get("lower") != nullptr, has_hi = t.table()->get("upper") != nullptr;
  v.lower = t.number("lower", 0.0, -1e300, 1e300);
  v.upper = t.number("upper", 0.0, -1e300, 1e300);
  v.levels = t.levels("levels", v.numeric);
  const long count = doe ? t.integer("count", 0, 0, 1000) : 0;
  v.linked = t.strings("linked");
  v.linked_factors = t.numbers("linked_factors");
  if (v.linked_factors.empty()) v.linked_factors.assign(v.linked.size(), 1.0);
  if (v.linked_factors.size() != v.linked.size())
    t.fail("linked_factors", fmt::format("has {} entries for {} linked keys", v.linked_factors.size(), v.linked.size()));
  const bool range = has_lo || has_hi;
  if (!v.levels.empty() && range) t.fail("levels", "give either levels or lower/upper, not both");
  if (!doe || v.levels.empty()) {
    if (!has_lo || !has_hi) t.fail(has_lo ? "upper" : "lower", fmt::format("is required: the bounds of {}", v.key));
    if (!(v.lower < v.upper))
      t.fail("lower", fmt::format("= {:g} with upper = {:g}: empty bounds for {} (admissible: lower < upper)", v.lower, v.upper, v.key));
  }
  if (!v.numeric && !doe) t.fail("levels", "optimization variables are numbers with bounds");
  if (doe && v.levels.empty() && count > 0) {
    for (long i = 0; i < count; ++i)
      v.levels.push_back(set_value(count == 1 ? 0.5 * (v.lower + v.upper) : v.lower + (v.upper - v.lower) * i / (count - 1.0)));
  }
  if (!v.numeric && v.linked.size() > 0) t.fail("linked", "linked keys need numeric levels");
  v.start = t.number("start", 0.5 * (v.lower + v.upper), v.lower, v.upper);
  // The key (and the linked keys) must exist in the case and accept the bounds / levels.
  std::vector<std::string> values;
  if (!v.levels.empty()) values = v.levels;
  else values = {set_value(v.lower), set_value(v.upper)};
  for (const auto& val : values) {
    try_key(read_case, p, t, "key", v.key, val);
    if (v.numeric)
      for (std::size_t i = 0; i < v.linked.size(); ++i)
        try_key(read_case, p, t, "linked", v.linked[i], set_value(v.linked_factors[i] * std::stod(val)));
  }
  t.check_unknown();
  return v;
}

}  // namespace

std::string set_value(double v) {
  std::string s = fmt::format("{:.12g}", v);
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";  // a TOML float, not an integer
  return s;
}

StudyPlan read_plan(const std::string& path, const std::string& kind, const CaseReader& read_case) {
  StudyPlan p;
  p.plan_file = path;
  p.kind = kind;
  toml::table root;
  {
    std::ifstream in(path);
    if (!in) throw PlanError(fmt::format("{}: cannot open the plan file", path));
    std::stringstream ss;
    ss << in.rdbuf();
    try {
      root = toml::parse(ss.str(), path);
    } catch (const toml::parse_error& e) {
      throw PlanError(fmt::format("{}:{}:{}: malformed TOML: {}", path, e.source().begin.line, e.source().begin.column,
                                  e.description()));
    }
  }
  const fs::path base = fs::path(path).parent_path();
  const auto sub = [&](const char* name) -> const toml::table* {
    const toml::node* n = root.get(name);
    if (n && !n->is_table()) throw PlanError(fmt::format("{}: [{}] must be a table", path, name));
    return n ? n->as_table() : nullptr;
  };
  const std::vector<std::string> sections =
      kind == "optimize" ? std::vector<std::string>{"study", "metrics", "variables", "objective", "constraints", "optimizer", "fidelity"}
                         : std::vector<std::string>{"study", "metrics", "factors", "design", "output"};
  PlanTable top(&root, path, "");
  for (const auto& [k, n] : root)
    if (std::find(sections.begin(), sections.end(), std::string(k.str())) == sections.end())
      top.fail(std::string(k.str()), fmt::format("unknown section of a {} plan (known: {})", kind, join(sections, ", ")));

  PlanTable st(sub("study"), path, "study.");
  if (!st.table()) throw PlanError(fmt::format("{}: [study] with case = \"...\" is required", path));
  p.case_file = st.string("case", "");
  if (p.case_file.empty()) st.fail("case", "is required: the base case file (relative to the plan's folder)");
  if (fs::path(p.case_file).is_relative()) p.case_file = (base / p.case_file).lexically_normal().string();
  if (!fs::exists(p.case_file)) st.fail("case", fmt::format("= \"{}\": no such file", p.case_file));
  p.output_dir = st.string("output", (fs::path("results") / "studies" / fs::path(path).stem()).string());
  p.sets = st.strings("sets");
  p.jobs = static_cast<int>(st.integer("jobs", 0, 0, 4096));
  p.threads = static_cast<int>(st.integer("threads", 1, 1, 1024));
  p.timeout = st.number("timeout", 0.0, 0.0, 1e9, "s");
  p.report = st.boolean("report", false);
  st.check_unknown();
  // The base case must read with the common overrides.
  try {
    (void)read_case(p.case_file, p.sets);
  } catch (const std::exception& e) {
    st.fail("sets", fmt::format("the base case does not read with these overrides: {}", e.what()));
  }

  reports::Thresholds& th = p.thresholds;
  PlanTable mt(sub("metrics"), path, "metrics.");
  th.fill_required = mt.number("fill_required", th.fill_required, 0.0, 1.0);
  th.fill_tolerance = mt.number("fill_tolerance", th.fill_tolerance, 1e-6, 10.0);
  th.fill_spacing = mt.number("fill_spacing", th.fill_spacing, 0.0, 1e6, "mm");
  th.press_capacity = mt.number("press_capacity", th.press_capacity, 0.0, 1e15, "N");
  th.locking_angle = mt.number("locking_angle", th.locking_angle, 0.0, 90.0, "deg");
  th.wrinkling_limit = mt.number("wrinkling_limit", th.wrinkling_limit, 0.0, 1e6);
  th.min_scaled_jacobian = mt.number("min_quality", th.min_scaled_jacobian, -1.0, 1.0);
  th.trim = mt.numbers("trim");
  if (!th.trim.empty() && (th.trim.size() != 4 || !(th.trim[0] < th.trim[1]) || !(th.trim[2] < th.trim[3])))
    mt.fail("trim", fmt::format("= {} must be [xmin, xmax, ymin, ymax] with xmin < xmax and ymin < ymax (mm)", mt.text("trim")));
  if (const toml::node* rn = mt.node("regions")) {
    const toml::array* ra = rn->as_array();
    if (!ra || !ra->is_array_of_tables()) mt.fail("regions", "must be [[metrics.regions]] tables with name and box");
    for (std::size_t i = 0; i < ra->size(); ++i) {
      PlanTable rt(ra->get(i)->as_table(), path, fmt::format("metrics.regions[{}].", i));
      reports::AlignmentRegion r;
      r.name = rt.string("name", "");
      if (r.name.empty() || r.name.find_first_of(" ,.\"") != std::string::npos)
        rt.fail("name", "is required: a name without spaces, commas, dots or quotes (the metric is alignment.<name>)");
      r.box = rt.numbers("box");
      if ((r.box.size() != 4 && r.box.size() != 6) || !(r.box[0] < r.box[1]) || !(r.box[2] < r.box[3]) ||
          (r.box.size() == 6 && !(r.box[4] < r.box[5])))
        rt.fail("box", fmt::format("= {} must be [xmin, xmax, ymin, ymax] or with [zmin, zmax], each min < max (mm)", rt.text("box")));
      rt.check_unknown();
      th.regions.push_back(std::move(r));
    }
  }
  mt.check_unknown();

  if (kind == "optimize") {
    PlanTable fi(sub("fidelity"), path, "fidelity.");
    p.coarse_sets = fi.strings("coarse");
    p.fine_sets = fi.strings("fine");
    p.confirm = static_cast<int>(fi.integer("confirm", 1, 0, 100));
    p.fine_evaluations = static_cast<int>(fi.integer("fine_evaluations", 0, 0, 100000));
    p.fine_step = fi.number("fine_step", 0.02, 1e-6, 1.0);
    if ((p.fine_evaluations > 0 || (fi.table() && fi.table()->get("confirm"))) && p.fine_sets.empty())
      fi.fail(p.fine_evaluations > 0 ? "fine_evaluations" : "confirm", "needs fidelity.fine: the overrides of the fine level");
    fi.check_unknown();
    for (const auto* which : {&p.coarse_sets, &p.fine_sets}) {
      std::vector<std::string> sets = p.sets;
      sets.insert(sets.end(), which->begin(), which->end());
      try {
        (void)read_case(p.case_file, sets);
      } catch (const std::exception& e) {
        fi.fail(which == &p.coarse_sets ? "coarse" : "fine", fmt::format("the base case does not read with these overrides: {}", e.what()));
      }
    }
  }

  const char* var_name = kind == "optimize" ? "variables" : "factors";
  const toml::node* vn = root.get(var_name);
  if (!vn) throw PlanError(fmt::format("{}: [[{}]] is required: the case keys to vary", path, var_name));
  const toml::array* va = vn->as_array();
  if (!va || !va->is_array_of_tables() || va->empty())
    throw PlanError(fmt::format("{}: {} must be one or more [[{}]] tables", path, var_name, var_name));
  for (std::size_t i = 0; i < va->size(); ++i) {
    PlanTable vt(va->get(i)->as_table(), path, fmt::format("{}[{}].", var_name, i));
    p.variables.push_back(read_variable(read_case, p, vt, kind == "doe"));
  }

  if (kind == "optimize") {
    PlanTable ob(sub("objective"), path, "objective.");
    if (!ob.table()) throw PlanError(fmt::format("{}: [objective] with metric = \"...\" is required", path));
    p.objective = ob.string("metric", "");
    if (p.objective.empty()) ob.fail("metric", "is required: the metric to minimize or maximize");
    check_metric(ob, "metric", p.objective, th);
    p.maximize = ob.string("sense", "minimize", {"minimize", "maximize"}) == "maximize";
    ob.check_unknown();
    if (const toml::node* cn = root.get("constraints")) {
      const toml::array* ca = cn->as_array();
      if (!ca || !ca->is_array_of_tables()) throw PlanError(fmt::format("{}: constraints must be [[constraints]] tables", path));
      for (std::size_t i = 0; i < ca->size(); ++i) {
        PlanTable ct(ca->get(i)->as_table(), path, fmt::format("constraints[{}].", i));
        StudyConstraint c;
        c.metric = ct.string("metric", "");
        if (c.metric.empty()) ct.fail("metric", "is required");
        check_metric(ct, "metric", c.metric, th);
        const bool has_min = ct.table()->get("min") != nullptr, has_max = ct.table()->get("max") != nullptr;
        c.min = ct.number("min", c.min, -1e300, 1e300);
        c.max = ct.number("max", c.max, -1e300, 1e300);
        if (!has_min && !has_max) ct.fail("min", "a constraint needs min (metric >= min) or max (metric <= max)");
        if (has_min && has_max && !(c.min <= c.max)) ct.fail("min", fmt::format("= {:g} above max = {:g}: no admissible value", c.min, c.max));
        ct.check_unknown();
        p.constraints.push_back(c);
      }
    }
    PlanTable op(sub("optimizer"), path, "optimizer.");
    p.algorithm = op.string("algorithm", "cobyla", optimize::algorithm_names());
    p.constraint_method = op.string("constraints", "auto", {"auto", "native", "auglag", "penalty"});
    if (p.constraint_method == "native" && !optimize::has_native_constraints(p.algorithm) && !p.constraints.empty())
      op.fail("constraints", fmt::format("= \"native\": {} has no native constraints (cobyla and isres have): use \"auglag\" or \"penalty\"", p.algorithm));
    p.max_evaluations = static_cast<int>(op.integer("max_evaluations", 40, 1, 100000));
    p.xtol_rel = op.number("xtol_rel", 1e-3, 0.0, 1.0);
    p.ftol_rel = op.number("ftol_rel", 0.0, 0.0, 1.0);
    p.initial_step = op.number("initial_step", 0.25, 1e-6, 1.0);
    p.penalty = op.number("penalty", 100.0, 0.0, 1e12);
    p.seed = static_cast<std::uint64_t>(op.integer("seed", 1, 0, 1L << 62));
    p.population = static_cast<int>(op.integer("population", 0, 0, 100000));
    op.check_unknown();
  } else {
    PlanTable de(sub("design"), path, "design.");
    p.design = de.string("type", "factorial", {"factorial", "lhs", "sobol"});
    p.points = static_cast<int>(de.integer("points", 0, 0, 1000000));
    p.seed = static_cast<std::uint64_t>(de.integer("seed", 1, 0, 1L << 62));
    p.skip = static_cast<int>(de.integer("skip", 0, 0, 1000000));
    if (p.design != "factorial" && p.points < 1) de.fail("points", fmt::format("is required for type = \"{}\": the number of cases (>= 1)", p.design));
    if (p.design == "sobol" && p.variables.size() > static_cast<std::size_t>(optimize::SOBOL_MAX_DIM))
      de.fail("type", fmt::format("= \"sobol\" supports at most {} factors ({} given)", optimize::SOBOL_MAX_DIM, p.variables.size()));
    de.check_unknown();
    for (std::size_t i = 0; i < p.variables.size(); ++i) {
      const StudyVariable& v = p.variables[i];
      if (p.design == "factorial" && v.levels.empty())
        throw PlanError(fmt::format("{}: factors[{}] ({}): a factorial design needs levels = [...] or lower, upper and count", path, i, v.key));
      if (p.design != "factorial" && !v.numeric)
        throw PlanError(fmt::format("{}: factors[{}] ({}): type = \"{}\" needs numeric ranges (lower, upper), not string levels", path, i, v.key, p.design));
    }
    PlanTable ou(sub("output"), path, "output.");
    p.columns = ou.strings("metrics");
    for (const auto& c : p.columns) check_metric(ou, "metrics", c, th);
    ou.check_unknown();
  }
  return p;
}

// ------------------------------------------------------------------------------------------
// Running points
// ------------------------------------------------------------------------------------------
namespace {

std::string self_executable() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string("lamiflow") : p.string();
}

std::string last_error_line(const fs::path& log) {
  std::ifstream in(log);
  std::string line, err, last;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    last = line;
    if (line.rfind("error:", 0) == 0) err = line.substr(6);
    else if (!err.empty() && line.rfind("  ", 0) == 0) err += " " + line.substr(2);
  }
  while (!err.empty() && err.front() == ' ') err.erase(err.begin());
  return err.empty() ? last : err;
}

Json status_json(const PointResult& r, const std::string& hash) {
  Json j;
  j["case_hash"] = hash;
  j["status"] = r.status;
  j["exit_code"] = r.exit_code;
  j["message"] = r.message;
  j["sets"] = r.sets;
  j["wall_seconds"] = r.wall_seconds;
  j["rank"] = r.rank;
  Json m = Json::object();
  for (const auto& [k, v] : r.metrics) m[k] = std::isfinite(v) ? Json(v) : Json(nullptr);
  j["metrics"] = m;
  return j;
}

/// Metrics of a finished run from its results.h5 (empty when it cannot be read).
std::map<std::string, double> read_metrics(const fs::path& dir, const reports::Thresholds& t, std::string& error) {
  std::map<std::string, double> out;
  try {
    reports::ResultsReader r((dir / "results.h5").string());
    const reports::RunMetrics m = reports::evaluate_run(r, t);
    for (const auto& nm : reports::metric_list(m, t)) out[nm.name] = nm.value;
  } catch (const std::exception& e) {
    error = e.what();
  }
  return out;
}

/// Fingerprint of the base case file's text: a point run on another version of the case is
/// not reused (files the case refers to, such as STL tools, are not included).
std::string case_hash(const std::string& case_file) {
  std::ifstream in(case_file, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return fmt::format("{:016x}", std::hash<std::string>{}(ss.str()));
}

/// A point already finished in `dir` with the same overrides on the same base case.
bool load_status(const fs::path& dir, const std::vector<std::string>& sets, const std::string& hash, PointResult& r) {
  std::ifstream in(dir / "status.json");
  if (!in) return false;
  try {
    const Json j = Json::parse(in);
    if (j.at("sets").get<std::vector<std::string>>() != sets) return false;
    if (j.value("case_hash", std::string()) != hash) return false;
    r.status = j.at("status").get<std::string>();
    r.exit_code = j.at("exit_code").get<int>();
    r.message = j.at("message").get<std::string>();
    r.wall_seconds = j.at("wall_seconds").get<double>();
    r.rank = j.value("rank", 0);
    for (const auto& [k, v] : j.at("metrics").items()) r.metrics[k] = v.is_number() ? v.get<double>() : NAN;
    return r.status == "done" || r.status == "failed";
  } catch (const std::exception&) {
    return false;
  }
}

/// FNV-1a, 64 bits: a fingerprint that is the same in every build (std::hash is not).
std::string fnv1a(const std::string& text) {
  std::uint64_t h = 1469598103934665603ULL;
  for (const unsigned char c : text) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  return fmt::format("{:016x}", h);
}

std::string file_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// The resolved plan as canonical text: every key that decides which points a study runs and
/// how (optimize/README.md "Plan fingerprint"), and the base case's text. Left out: where and
/// how fast it runs (output folder, jobs, timeout, report) and, of an optimization, its budget
/// (max_evaluations, fine_evaluations, xtol_rel, ftol_rel: raising them continues the same
/// search); of a DOE, [metrics] too, since its metrics are read again from each results.h5.
std::string plan_canonical(const StudyPlan& p) {
  std::string t = fmt::format("kind={}\n", p.kind);
  for (const auto& s : p.sets) t += "set=" + s + "\n";
  for (const auto& v : p.variables) {
    t += fmt::format("variable={} [{:.17g}, {:.17g}] start={:.17g} numeric={}\n", v.key, v.lower, v.upper, v.start, v.numeric);
    for (const auto& l : v.levels) t += "  level=" + l + "\n";
    for (std::size_t i = 0; i < v.linked.size(); ++i)
      t += fmt::format("  linked={} x{:.17g}\n", v.linked[i], i < v.linked_factors.size() ? v.linked_factors[i] : 1.0);
  }
  if (p.kind == "doe") {
    t += fmt::format("design={} points={} skip={} seed={}\n", p.design, p.points, p.skip, p.seed);
  } else {
    t += fmt::format("objective={} maximize={} algorithm={} constraints={} seed={} population={} initial_step={:.17g} "
                     "penalty={:.17g} confirm={} fine_step={:.17g}\n",
                     p.objective, p.maximize, p.algorithm, p.constraint_method, p.seed, p.population, p.initial_step, p.penalty,
                     p.confirm, p.fine_step);
    for (const auto& c : p.constraints) t += fmt::format("constraint={} [{:.17g}, {:.17g}]\n", c.metric, c.min, c.max);
    for (const auto& s : p.coarse_sets) t += "coarse=" + s + "\n";
    for (const auto& s : p.fine_sets) t += "fine=" + s + "\n";
    const reports::Thresholds& h = p.thresholds;
    t += fmt::format("metrics={:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g}\n", h.fill_required,
                     h.fill_tolerance, h.press_capacity, h.press_force_allowance, h.locking_angle, h.wrinkling_limit,
                     h.min_scaled_jacobian, h.gap_tolerance, h.fill_spacing);
    for (const double x : h.trim) t += fmt::format("trim={:.17g}\n", x);
    for (const auto& r : h.regions) {
      t += "region=" + r.name;
      for (const double x : r.box) t += fmt::format(" {:.17g}", x);
      t += "\n";
    }
  }
  return t + "case:\n" + file_text(p.case_file);
}

/// The study folder remembers the fingerprint of its plan (plan.json); another plan is refused
/// (PlanError naming both), the same plan resumes. A folder without plan.json takes this plan's.
void claim_study_folder(const StudyPlan& p, const std::string& dir, bool write) {
  const std::string fp = fnv1a(plan_canonical(p));
  const fs::path file = fs::path(dir) / "plan.json";
  if (fs::exists(file)) {
    Json j;
    try {
      std::ifstream in(file);
      j = Json::parse(in);
    } catch (const std::exception& e) {
      throw PlanError(fmt::format("{}: cannot be read ({}): remove it to run {} into {}", file.string(), e.what(), p.plan_file, dir));
    }
    const std::string old = j.value("fingerprint", std::string());
    if (old == fp) return;
    throw PlanError(fmt::format(
        "{} holds the study of another plan: {} (case {}, {} study, fingerprint {}) is not {} (case {}, {} study, fingerprint {}); "
        "the plan or its base case changed: choose another -o, or remove the folder to start over",
        dir, j.value("plan", std::string("?")), j.value("case", std::string("?")), j.value("kind", std::string("?")), old, p.plan_file,
        p.case_file, p.kind, fp));
  }
  if (!write) return;
  Json j;
  j["fingerprint"] = fp;
  j["plan"] = p.plan_file;
  j["plan_path"] = fs::absolute(p.plan_file).lexically_normal().string();  // for `lamiflow report STUDY_DIR`
  j["case"] = p.case_file;
  j["kind"] = p.kind;
  const fs::path tmp = file.string() + ".tmp";
  std::ofstream(tmp) << j.dump(1) << "\n";
  std::error_code ec;
  fs::rename(tmp, file, ec);
  if (ec) throw PlanError(fmt::format("{}: cannot be written: {}", file.string(), ec.message()));
}

/// Points of a study folder with a finished status.json.
int n_evaluations_done(const std::string& dir) {
  int n = 0;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    std::ifstream in(e.path() / "status.json");
    if (!in) continue;
    try {
      const std::string st = Json::parse(in).value("status", std::string());
      n += st == "done" || st == "failed";
    } catch (const std::exception&) {
    }
  }
  return n;
}

// SIGINT and SIGTERM during a study: the handler only records the signal; run_points forwards
// it once to every running point (each in its own process group, so that a terminal's Ctrl-C
// reaches the study alone), waits for them, marks them interrupted and starts no other.
// SA_RESETHAND: a second signal ends the study at once.
volatile std::sig_atomic_t g_study_signal = 0;

extern "C" void on_study_signal(int sig) { g_study_signal = sig; }

class StudySignals {
 public:
  StudySignals() : m_scope(cleared()) {}
  static int signal() { return g_study_signal; }

 private:
  /// The record is cleared before the handler is installed: a signal in between is not lost.
  static void (*cleared())(int) {
    g_study_signal = 0;
    return on_study_signal;
  }
  reports::ScopedStopSignals m_scope;
};

const char* signal_name(int sig) { return sig == SIGTERM ? "SIGTERM" : "SIGINT"; }

struct Running {
  pid_t pid;
  std::size_t index;
  std::chrono::steady_clock::time_point start;
};

pid_t spawn_run(const std::string& exe, const std::string& case_file, const fs::path& dir, const std::vector<std::string>& sets,
                bool report, int threads) {
  // --overwrite: the point's folder is the study's; a point run again replaces its old run.
  std::vector<std::string> args = {exe, "run", case_file, "-o", dir.string(), "-q", "--overwrite"};
  if (!report) args.push_back("--no-report");
  for (const auto& s : sets) {
    args.push_back("--set");
    args.push_back(s);
  }
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  // The environment with OMP_NUM_THREADS = threads (each point single-threaded by default:
  // the study runs several at once).
  std::vector<std::string> env;
  for (char** e = environ; *e; ++e)
    if (std::string(*e).rfind("OMP_NUM_THREADS=", 0) != 0) env.emplace_back(*e);
  env.push_back("OMP_NUM_THREADS=" + std::to_string(threads));
  std::vector<char*> envp;
  for (auto& e : env) envp.push_back(e.data());
  envp.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  const std::string log = (dir / "log.txt").string();
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  // Its own process group: a terminal's Ctrl-C goes to the study, which forwards it once.
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP);
  posix_spawnattr_setpgroup(&attr, 0);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, exe.c_str(), &fa, &attr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&fa);
  posix_spawnattr_destroy(&attr);
  if (rc != 0) throw std::runtime_error(fmt::format("cannot start {}: {}", exe, std::strerror(rc)));
  return pid;
}

}  // namespace

std::vector<PointResult> run_points(const StudyPlan& plan, const std::string& study_dir,
                                    const std::vector<std::pair<std::string, std::vector<std::string>>>& points,
                                    const StudyRunOptions& o, int jobs) {
  const std::string exe = o.executable.empty() ? self_executable() : o.executable;
  const std::string hash = case_hash(plan.case_file);
  std::vector<PointResult> res(points.size());
  std::vector<std::size_t> todo;
  for (std::size_t i = 0; i < points.size(); ++i) {
    res[i].folder = points[i].first;
    res[i].sets = points[i].second;
    const fs::path dir = fs::path(study_dir) / points[i].first;
    if (load_status(dir, res[i].sets, hash, res[i])) {
      res[i].cached = true;
      if (res[i].status == "done" && fs::exists(dir / "results.h5")) {
        // Metrics again from results.h5: the plan's [metrics] may have changed since.
        std::string err;
        auto m = read_metrics(dir, plan.thresholds, err);
        if (err.empty()) res[i].metrics = std::move(m);
      }
      continue;
    }
    todo.push_back(i);
  }
  if (o.load_only) {
    for (const std::size_t i : todo) {
      res[i].status = "not run";
      res[i].message = "not run yet: no status.json with these overrides";
    }
    return res;
  }
  jobs = std::max(1, jobs);
  std::vector<Running> running;
  std::size_t next = 0;
  const auto finish = [&](const Running& r, int status, bool timed_out) {
    PointResult& p = res[r.index];
    p.rank = o.rank;
    const fs::path dir = fs::path(study_dir) / p.folder;
    p.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - r.start).count();
    p.exit_code = timed_out ? 124 : (WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status));
    if (timed_out) {
      p.status = "failed";
      p.message = fmt::format("timed out after {:g} s (study.timeout)", plan.timeout);
    } else if (StudySignals::signal() != 0 && p.exit_code != 0) {
      // Stopped by the study's SIGINT/SIGTERM: not finished, so a rerun of the study runs it again.
      p.status = "interrupted";
      p.message = fmt::format("interrupted ({} to the study): rerun the study to run this point again", signal_name(StudySignals::signal()));
    } else if (p.exit_code == 0) {
      std::string err;
      p.metrics = read_metrics(dir, plan.thresholds, err);
      p.status = err.empty() ? "done" : "failed";
      if (!err.empty()) p.message = "results.h5 could not be evaluated: " + err;
    } else {
      p.status = "failed";
      const std::string why = last_error_line(dir / "log.txt");
      p.message = WIFSIGNALED(status) ? fmt::format("killed by signal {}: {}", WTERMSIG(status), why)
                  : p.exit_code == 2  ? "bad input (exit 2): " + why
                  : p.exit_code == 3  ? "unstable run (exit 3): " + why
                  : p.exit_code == 4  ? "a write failed (exit 4): " + why
                  : p.exit_code == 130 ? "interrupted (exit 130): " + why
                                      : fmt::format("exit {}: {}", p.exit_code, why);
    }
    std::ofstream(dir / "status.json") << status_json(p, hash).dump(1) << "\n";
    if (!o.quiet)
      fmt::print(stderr, "  {} {} ({:.1f} s){}\n", p.folder, p.status, p.wall_seconds, p.message.empty() ? "" : ": " + p.message);
  };
  bool forwarded = false;
  while ((next < todo.size() && StudySignals::signal() == 0) || !running.empty()) {
    if (StudySignals::signal() != 0 && !forwarded) {
      forwarded = true;
      if (!o.quiet && !running.empty())
        fmt::print(stderr, "{}: stopping {} running point{} (each ends after its current step)\n", signal_name(StudySignals::signal()),
                   running.size(), running.size() == 1 ? "" : "s");
      for (const Running& r : running) ::kill(r.pid, StudySignals::signal());
    }
    while (next < todo.size() && static_cast<int>(running.size()) < jobs && StudySignals::signal() == 0) {
      const std::size_t i = todo[next++];
      const fs::path dir = fs::path(study_dir) / res[i].folder;
      fs::create_directories(dir);
      fs::remove(dir / "status.json");
      fs::remove(dir / "results.h5");
      running.push_back({spawn_run(exe, plan.case_file, dir, res[i].sets, plan.report, plan.threads), i, std::chrono::steady_clock::now()});
    }
    bool any = false;
    for (std::size_t k = 0; k < running.size();) {
      int status = 0;
      const pid_t w = waitpid(running[k].pid, &status, WNOHANG);
      bool timed_out = false;
      if (w == 0 && plan.timeout > 0 &&
          std::chrono::duration<double>(std::chrono::steady_clock::now() - running[k].start).count() > plan.timeout) {
        kill(running[k].pid, SIGKILL);
        waitpid(running[k].pid, &status, 0);
        timed_out = true;
      } else if (w == 0) {
        ++k;
        continue;
      }
      finish(running[k], status, timed_out);
      running.erase(running.begin() + static_cast<std::ptrdiff_t>(k));
      any = true;
    }
    if (!any && !running.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return res;
}

// ------------------------------------------------------------------------------------------
// Optimization
// ------------------------------------------------------------------------------------------
namespace {

std::vector<std::string> variable_sets(const StudyPlan& p, const std::vector<double>& x) {
  std::vector<std::string> s;
  for (std::size_t i = 0; i < p.variables.size(); ++i) {
    const StudyVariable& v = p.variables[i];
    s.push_back(v.key + "=" + set_value(x[i]));
    for (std::size_t k = 0; k < v.linked.size(); ++k) s.push_back(v.linked[k] + "=" + set_value(v.linked_factors[k] * x[i]));
  }
  return s;
}

double metric_of(const PointResult& r, const std::string& name) {
  const auto it = r.metrics.find(name);
  return it == r.metrics.end() ? NAN : it->second;
}

/// An evaluation from its point: objective, constraint values, feasibility.
OptimizationRecord make_record(const StudyPlan& p, const std::vector<double>& x, const PointResult& r, const std::string& stage) {
  OptimizationRecord rec;
  rec.stage = stage;
  rec.x = x;
  rec.point = r;
  rec.objective = metric_of(r, p.objective);
  for (const auto& c : p.constraints) rec.constraint_values.push_back(metric_of(r, c.metric));
  rec.feasible = r.status == "done" && std::isfinite(rec.objective);
  for (std::size_t i = 0; i < p.constraints.size(); ++i) {
    const double v = rec.constraint_values[i];
    if (!(v >= p.constraints[i].min && v <= p.constraints[i].max)) rec.feasible = false;
  }
  return rec;
}

/// The reported optimum: the best feasible evaluation of the last stage (search; with
/// [fidelity], confirm, or fine where the search went on on the fine sets).
const OptimizationRecord* best_record(const StudyPlan& p, const std::vector<OptimizationRecord>& history) {
  std::string last_stage = "search";
  if (!p.fine_sets.empty())
    last_stage = p.fine_evaluations > 0 && std::any_of(history.begin(), history.end(), [](const auto& h) { return h.stage == "fine"; })
                     ? "fine" : "confirm";
  const OptimizationRecord* best = nullptr;
  for (const auto& h : history) {
    if (!h.feasible || h.stage != last_stage) continue;
    if (!best || (p.maximize ? h.objective > best->objective : h.objective < best->objective)) best = &h;
  }
  return best;
}

/// study.json: what a finished study knows beyond its points (run time; optimizer status).
void write_study_json(const fs::path& dir, const Json& j) {
  const fs::path tmp = dir / "study.json.tmp";
  std::ofstream(tmp) << j.dump(1) << "\n";
  std::error_code ec;
  fs::rename(tmp, dir / "study.json", ec);
}

Json read_json_file(const fs::path& file) {
  std::ifstream in(file);
  if (!in) return Json();
  try {
    return Json::parse(in);
  } catch (const std::exception&) {
    return Json();
  }
}

}  // namespace

int optimize_study(const std::string& plan_file, const StudyRunOptions& o, const CaseReader& read_case) {
  StudyPlan p;
  try {
    p = read_plan(plan_file, "optimize", read_case);
  } catch (const std::exception& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return 2;
  }
  const std::string dir = o.output_dir.empty() ? p.output_dir : o.output_dir;
  try {
    fs::create_directories(dir);
    claim_study_folder(p, dir, true);
  } catch (const std::exception& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return 2;
  }
  const StudySignals signals;
  const auto interrupted = [&] {
    fmt::print(stderr, "interrupted: {}: the study stopped; rerun the same command to resume it ({} evaluations kept in {})\n",
               signal_name(StudySignals::signal()), n_evaluations_done(dir), dir);
    return 130;
  };
  const auto t0 = std::chrono::steady_clock::now();
  // The cache: every finished point of this study folder by its overrides (a rerun resumes).
  std::map<std::vector<std::string>, std::string> folder_of;
  int n_folders = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_directory() || e.path().filename().string().rfind("eval_", 0) != 0) continue;
    ++n_folders;
    std::ifstream in(e.path() / "status.json");
    if (!in) continue;
    try {
      const Json j = Json::parse(in);
      // Folders of another version of the base case are rerun in place (run_points checks).
      folder_of[j.at("sets").get<std::vector<std::string>>()] = e.path().filename().string();
    } catch (const std::exception&) {
    }
  }
  std::vector<OptimizationRecord> history;
  // The evaluation log (one JSON line per evaluation, in order; `lamiflow report STUDY_DIR`
  // rebuilds the history from it and the points' status.json). A rerun starts it again.
  const fs::path log_file = fs::path(dir) / "evaluations.jsonl";
  std::ofstream(log_file, std::ios::trunc).close();
  const auto eval_point = [&](const std::vector<double>& x, const std::vector<std::string>& fidelity, const char* stage) {
    std::vector<std::string> sets = p.sets;
    sets.insert(sets.end(), fidelity.begin(), fidelity.end());
    const auto vs = variable_sets(p, x);
    sets.insert(sets.end(), vs.begin(), vs.end());
    std::string folder;
    if (auto it = folder_of.find(sets); it != folder_of.end()) folder = it->second;
    else {
      do folder = fmt::format("eval_{:04d}", ++n_folders);
      while (fs::exists(fs::path(dir) / folder));
      folder_of[sets] = folder;
    }
    PointResult r = run_points(p, dir, {{folder, sets}}, o, 1).front();
    if (StudySignals::signal() != 0) throw std::runtime_error("interrupted");  // NLopt stops; optimize_study returns 130
    OptimizationRecord rec = make_record(p, x, r, stage);
    history.push_back(rec);
    {
      Json line;
      line["stage"] = stage;
      line["folder"] = folder;
      line["x"] = x;
      line["sets"] = sets;
      line["cached"] = r.cached;
      std::ofstream(log_file, std::ios::app) << line.dump() << "\n";
    }
    return rec;
  };
  const auto to_eval = [&](const OptimizationRecord& rec) {
    optimize::Evaluation e;
    e.ok = rec.point.status == "done" && std::isfinite(rec.objective);
    e.f = p.maximize ? -rec.objective : rec.objective;
    for (std::size_t i = 0; i < p.constraints.size(); ++i) {
      const StudyConstraint& c = p.constraints[i];
      const double v = rec.constraint_values[i];
      // Scaled by the limit so that every constraint is O(1): g <= 0 feasible.
      double g = -1e300;
      if (c.min > -1e300) g = std::max(g, (c.min - v) / std::max(std::abs(c.min), 1e-12));
      if (c.max < 1e300) g = std::max(g, (v - c.max) / std::max(std::abs(c.max), 1e-12));
      e.g.push_back(std::isfinite(v) ? g : 1.0);
    }
    return e;
  };
  std::vector<double> lo, hi, x0;
  for (const auto& v : p.variables) lo.push_back(v.lower), hi.push_back(v.upper), x0.push_back(v.start);
  optimize::MinimizeOptions mo;
  mo.algorithm = p.algorithm;
  mo.constraints = p.constraint_method;
  mo.penalty = p.penalty;
  mo.max_evaluations = p.max_evaluations;
  mo.xtol_rel = p.xtol_rel;
  mo.ftol_rel = p.ftol_rel;
  mo.initial_step = p.initial_step;
  mo.seed = p.seed;
  mo.population = p.population;
  if (!o.quiet)
    fmt::print(stderr, "optimize {}: {} variables, {} constraints, {} (at most {} evaluations) -> {}\n", plan_file,
               p.variables.size(), p.constraints.size(), p.algorithm, p.max_evaluations, dir);
  optimize::MinimizeResult res;
  try {
    res = optimize::minimize([&](const std::vector<double>& x) { return to_eval(eval_point(x, p.coarse_sets, "search")); },
                             lo, hi, x0, p.constraints.size(), mo);
  } catch (const std::exception& e) {
    if (StudySignals::signal() != 0) return interrupted();
    fmt::print(stderr, "error: {}: {}\n", plan_file, e.what());
    return 2;
  }
  if (StudySignals::signal() != 0) return interrupted();
  // Multi-fidelity: the best distinct feasible points of the search again on the fine sets.
  std::vector<const OptimizationRecord*> ranked;
  for (const auto& h : history)
    if (h.feasible && h.stage == std::string("search")) ranked.push_back(&h);
  std::stable_sort(ranked.begin(), ranked.end(), [&](const auto* a, const auto* b) {
    return p.maximize ? a->objective > b->objective : a->objective < b->objective;
  });
  std::vector<std::vector<double>> confirm;
  for (const auto* r : ranked) {
    if (static_cast<int>(confirm.size()) >= p.confirm) break;
    if (std::find(confirm.begin(), confirm.end(), r->x) == confirm.end()) confirm.push_back(r->x);
  }
  const bool multi = !p.fine_sets.empty();
  if (multi && p.fine_evaluations > 0 && !confirm.empty()) {
    // Coarse to fine: the search goes on on the fine level from the coarse optimum.
    optimize::MinimizeOptions fo = mo;
    fo.max_evaluations = p.fine_evaluations;
    fo.initial_step = p.fine_step;
    try {
      const auto fine = optimize::minimize([&](const std::vector<double>& x) { return to_eval(eval_point(x, p.fine_sets, "fine")); },
                                           lo, hi, confirm.front(), p.constraints.size(), fo);
      res.status += ", fine: " + fine.status;
      res.evaluations += fine.evaluations;
    } catch (const std::exception& e) {
      if (StudySignals::signal() != 0) return interrupted();
      fmt::print(stderr, "error: {}: {}\n", plan_file, e.what());
      return 2;
    }
  } else if (multi) {
    try {
      for (const auto& x : confirm) eval_point(x, p.fine_sets, "confirm");
    } catch (const std::exception&) {
      if (StudySignals::signal() != 0) return interrupted();
      throw;
    }
  }
  OptimizationSummary sum;
  sum.plan = &p;
  sum.result_x = res.x;
  sum.status = res.status;
  sum.method = res.method;
  sum.evaluations = res.evaluations;
  sum.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const OptimizationRecord* best = best_record(p, history);
  sum.best = best;
  write_study_json(dir, Json{{"kind", "optimize"}, {"status", sum.status}, {"method", sum.method}, {"evaluations", sum.evaluations},
                             {"wall_seconds", sum.wall_seconds}, {"log_lines", history.size()}});
  write_optimization_outputs(dir, sum, history);
  if (!o.quiet) {
    if (best)
      fmt::print(stderr, "optimum ({}, {}): {} = {:.6g} at {} ({} evaluations, {} run, the others from the cache; {:.1f} s); history: {}\n",
                 best->stage, res.status, p.objective, best->objective, join(variable_sets(p, best->x), ", "),
                 history.size(), std::count_if(history.begin(), history.end(), [](const auto& h) { return !h.point.cached; }),
                 sum.wall_seconds, (fs::path(dir) / "history.csv").string());
    else
      fmt::print(stderr, "no feasible point found ({}): {}\n", res.status, infeasibility_summary(p, history));
  }
  return best ? 0 : 1;
}

// ------------------------------------------------------------------------------------------
// Design of experiments
// ------------------------------------------------------------------------------------------
std::vector<DoePoint> doe_points(const StudyPlan& p) {
  const std::size_t d = p.variables.size();
  std::vector<DoePoint> out;
  const auto make = [&](const std::vector<std::string>& values) {
    DoePoint pt;
    for (std::size_t k = 0; k < d; ++k) {
      const StudyVariable& v = p.variables[k];
      pt.sets.push_back(v.key + "=" + values[k]);
      double x = NAN;
      if (v.numeric) {
        x = std::stod(values[k]);
        for (std::size_t i = 0; i < v.linked.size(); ++i) pt.sets.push_back(v.linked[i] + "=" + set_value(v.linked_factors[i] * x));
      }
      pt.value.push_back(x);
    }
    out.push_back(std::move(pt));
  };
  if (p.design == "factorial") {
    std::vector<int> levels;
    for (const auto& v : p.variables) levels.push_back(static_cast<int>(v.levels.size()));
    for (const auto& row : optimize::full_factorial(levels)) {
      std::vector<std::string> vals;
      for (std::size_t k = 0; k < d; ++k) vals.push_back(p.variables[k].levels[static_cast<std::size_t>(row[k])]);
      make(vals);
    }
    return out;
  }
  const optimize::Design u = p.design == "lhs" ? optimize::latin_hypercube(p.points, static_cast<int>(d), p.seed)
                                               : optimize::sobol(p.points, static_cast<int>(d), p.skip);
  for (const auto& row : u) {
    std::vector<std::string> vals;
    for (std::size_t k = 0; k < d; ++k) {
      const StudyVariable& v = p.variables[k];
      // A factor with levels takes the level of the stratum; a range maps linearly.
      if (!v.levels.empty()) {
        const std::size_t i = std::min(v.levels.size() - 1, static_cast<std::size_t>(row[k] * v.levels.size()));
        vals.push_back(v.levels[i]);
      } else {
        vals.push_back(set_value(v.lower + row[k] * (v.upper - v.lower)));
      }
    }
    make(vals);
  }
  return out;
}

int doe_study(const std::string& plan_file, const StudyRunOptions& o, const CaseReader& read_case) {
  MpiSession mpi;
  StudyPlan p;
  try {
    p = read_plan(plan_file, "doe", read_case);
  } catch (const std::exception& e) {
    if (mpi.rank == 0) fmt::print(stderr, "error: {}\n", e.what());
    return 2;
  }
  if (started_by_mpirun() && !mpi_available() && !o.quiet)
    fmt::print(stderr, "note: {}; every rank runs every case\n", mpi_note());
  const std::string dir = o.output_dir.empty() ? p.output_dir : o.output_dir;
  try {
    fs::create_directories(dir);
    claim_study_folder(p, dir, mpi.rank == 0);  // every rank checks, rank 0 writes
  } catch (const std::exception& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return 2;
  }
  const StudySignals signals;
  StudyRunOptions ro = o;
  ro.rank = mpi.rank;
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<DoePoint> pts = doe_points(p);
  std::vector<std::pair<std::string, std::vector<std::string>>> all, mine;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    std::vector<std::string> sets = p.sets;
    sets.insert(sets.end(), pts[i].sets.begin(), pts[i].sets.end());
    all.emplace_back(fmt::format("case_{:04d}", i + 1), sets);
    if (static_cast<int>(i % static_cast<std::size_t>(mpi.size)) == mpi.rank) mine.push_back(all.back());
  }
  int jobs = o.jobs >= 0 ? o.jobs : p.jobs;
  if (jobs <= 0) jobs = std::max(1, static_cast<int>(std::thread::hardware_concurrency()) / std::max(1, mpi.size));
  if (!o.quiet && mpi.rank == 0)
    fmt::print(stderr, "doe {}: {} design, {} cases, {} at a time{} -> {}\n", plan_file, p.design, all.size(), jobs,
               mpi.size > 1 ? fmt::format(" on each of {} MPI ranks", mpi.size) : "", dir);
  try {
    const std::vector<PointResult> ran = run_points(p, dir, mine, ro, jobs);
    if (StudySignals::signal() != 0) {
      const auto n = [&](const char* st) { return std::count_if(ran.begin(), ran.end(), [&](const PointResult& r) { return r.status == st; }); };
      fmt::print(stderr,
                 "interrupted: {}: {} cases interrupted, {} not started, {} finished; rerun the same command to resume\n",
                 signal_name(StudySignals::signal()), n("interrupted"), n(""), n("done") + n("failed"));
      return 130;
    }
  } catch (const std::exception& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return 2;
  }
  mpi.barrier();
  if (mpi.rank != 0) return 0;
  // Rank 0: every case from its status.json (run here, by another rank, or before).
  StudyRunOptions quiet = o;
  quiet.quiet = true;
  const std::vector<PointResult> res = run_points(p, dir, all, quiet, 1);
  DoeSummary sum;
  sum.plan = &p;
  sum.points = &pts;
  sum.results = &res;
  sum.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  sum.ranks = mpi.size;
  write_study_json(dir, Json{{"kind", "doe"}, {"wall_seconds", sum.wall_seconds}, {"ranks", sum.ranks}});
  write_doe_outputs(dir, sum);
  const auto failed = std::count_if(res.begin(), res.end(), [](const PointResult& r) { return r.status != "done"; });
  if (!o.quiet)
    fmt::print(stderr, "doe: {} cases, {} done, {} failed, {:.1f} s; summary: {}\n", res.size(), res.size() - failed, failed,
               sum.wall_seconds, (fs::path(dir) / "summary.csv").string());
  return failed == 0 ? 0 : 1;
}

// ------------------------------------------------------------------------------------------
// `lamiflow report STUDY_DIR`
// ------------------------------------------------------------------------------------------
bool is_study_dir(const std::string& dir) { return fs::is_regular_file(fs::path(dir) / "plan.json"); }

int report_study(const std::string& dir_s, const CaseReader& read_case) {
  const fs::path dir(dir_s);
  try {
    const Json pj = read_json_file(dir / "plan.json");
    const std::string kind = pj.is_object() ? pj.value("kind", std::string()) : std::string();
    if (kind != "doe" && kind != "optimize")
      throw PlanError(fmt::format("{}: not the plan.json of a study (no \"kind\": \"doe\" or \"optimize\")", (dir / "plan.json").string()));
    // The plan: where it was (absolute), else as it was given.
    std::string plan_file;
    for (const char* k : {"plan_path", "plan"})
      if (const std::string c = pj.value(k, std::string()); plan_file.empty() && !c.empty() && fs::is_regular_file(c)) plan_file = c;
    if (plan_file.empty())
      throw PlanError(fmt::format("{}: the study's plan {} is not there any more; the study page is built from the plan and the points' files",
                                  (dir / "plan.json").string(), pj.value("plan_path", pj.value("plan", std::string("?")))));
    const StudyPlan p = read_plan(plan_file, kind, read_case);
    if (fnv1a(plan_canonical(p)) != pj.value("fingerprint", std::string()))
      throw PlanError(fmt::format("{}: the plan {} or its base case {} changed since the study ran (fingerprint {} there, {} now): "
                                  "rerun the study to update it",
                                  (dir / "plan.json").string(), plan_file, p.case_file, pj.value("fingerprint", std::string("?")),
                                  fnv1a(plan_canonical(p))));
    // The page names the plan and the base case as the study command was given them.
    StudyPlan shown = p;
    shown.plan_file = pj.value("plan", p.plan_file);
    shown.case_file = pj.value("case", p.case_file);
    const Json sj = read_json_file(dir / "study.json");
    const bool finished = sj.is_object() && sj.value("kind", std::string()) == kind;
    StudyRunOptions lo;
    lo.quiet = true;
    lo.load_only = true;
    if (kind == "doe") {
      const std::vector<DoePoint> pts = doe_points(p);
      std::vector<std::pair<std::string, std::vector<std::string>>> all;
      for (std::size_t i = 0; i < pts.size(); ++i) {
        std::vector<std::string> sets = p.sets;
        sets.insert(sets.end(), pts[i].sets.begin(), pts[i].sets.end());
        all.emplace_back(fmt::format("case_{:04d}", i + 1), sets);
      }
      const std::vector<PointResult> res = run_points(p, dir_s, all, lo, 1);
      DoeSummary sum;
      sum.plan = &shown;
      sum.points = &pts;
      sum.results = &res;
      sum.wall_seconds = finished ? sj.value("wall_seconds", std::nan("")) : std::nan("");
      sum.ranks = finished ? sj.value("ranks", 1) : 1;
      write_doe_outputs(dir_s, sum);
      const auto n = [&](const char* st) { return std::count_if(res.begin(), res.end(), [&](const PointResult& r) { return r.status == st; }); };
      fmt::print(stderr, "report: {} (DOE, {} cases: {} done, {} failed, {} not run)\n", (dir / "index.html").string(), res.size(), n("done"),
                 n("failed"), n("not run"));
      return 0;
    }
    // Optimization: the history from the evaluation log, each point from its status.json.
    std::vector<OptimizationRecord> history;
    std::ifstream log(dir / "evaluations.jsonl");
    if (!log) throw PlanError(fmt::format("{}: no evaluation log (evaluations.jsonl; studies run before it was written need a rerun)", dir_s));
    std::string line;
    while (std::getline(log, line)) {
      if (line.empty()) continue;
      Json j;
      try {
        j = Json::parse(line);
      } catch (const std::exception&) {
        break;  // a line cut short by a crash
      }
      PointResult r = run_points(p, dir_s, {{j.at("folder").get<std::string>(), j.at("sets").get<std::vector<std::string>>()}}, lo, 1).front();
      r.cached = j.value("cached", false);
      history.push_back(make_record(p, j.at("x").get<std::vector<double>>(), r, j.at("stage").get<std::string>()));
    }
    OptimizationSummary sum;
    sum.plan = &shown;
    sum.status = finished ? sj.value("status", std::string()) : std::string("not finished (no study.json: the study stopped early)");
    sum.method = finished ? sj.value("method", std::string()) : p.algorithm;
    sum.evaluations = finished ? sj.value("evaluations", 0) : static_cast<int>(history.size());
    sum.wall_seconds = finished ? sj.value("wall_seconds", std::nan("")) : std::nan("");
    sum.best = best_record(p, history);
    if (sum.best) sum.result_x = sum.best->x;
    write_optimization_outputs(dir_s, sum, history);
    fmt::print(stderr, "report: {} (optimization, {} evaluations{})\n", (dir / "index.html").string(), history.size(),
               sum.best ? ", optimum in " + sum.best->point.folder : ", no feasible point");
    return 0;
  } catch (const std::exception& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return 2;
  }
}

}  // namespace lamiflow::study
