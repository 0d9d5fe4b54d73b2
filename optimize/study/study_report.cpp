#include "optimize/study/study_report.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include <fmt/format.h>

#include "reports/html_report.hpp"
#include "reports/report_templates.hpp"
#include "reports/table_file.hpp"

namespace lamiflow::study {
namespace fs = std::filesystem;
using reports::html_escape;

namespace {

std::string num(double v) { return std::isfinite(v) ? fmt::format("{:.8g}", v) : ""; }
std::string js(double v) { return std::isfinite(v) ? fmt::format("{:.8g}", v) : "null"; }
std::string js_str(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    if (c == '\n') {
      o += "\\n";
      continue;
    }
    if (c == '<') {
      o += "\\u003c";
      continue;
    }
    o += c;
  }
  return o + "\"";
}

/// The study's run time, or why there is none (`lamiflow report` of a study that did not finish).
std::string wall_text(double s) { return std::isfinite(s) ? fmt::format("{:.1f} s", s) : std::string("run time not recorded (the study did not finish)"); }

/// A point's folder name, linked to its own report where the plan wrote one ([output] report = true).
std::string folder_link(const fs::path& dir, const std::string& folder) {
  if (!fs::exists(dir / folder / "report" / "index.html")) return html_escape(folder);
  return fmt::format("<a href=\"{0}/report/index.html\">{0}</a>", html_escape(folder));
}

std::string unit_of(const StudyPlan& p, const std::string& metric) {
  for (const auto& m : reports::metric_catalog(p.thresholds))
    if (m.name == metric) return m.unit;
  return "";
}

void copy_chart_js(const fs::path& dir) {
  for (const char* f : {"chart.umd.min.js", "chart.js.LICENSE.md"}) std::ofstream(dir / f, std::ios::binary) << reports::template_text(f);
}

const char* PAGE_STYLE =
    "body{font-family:sans-serif;margin:2em;max-width:1200px}table{border-collapse:collapse;font-size:90%}"
    "td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}th{background:#eee}.fail{color:#b00}"
    ".charts{display:flex;flex-wrap:wrap;gap:1em}.chart{width:560px;height:360px}td.l,th.l{text-align:left}";

/// A scatter/line chart helper in the page (datasets: {label, data: [{x, y}], line?, color}).
const char* CHART_HELPER = R"JS(
// Errors are recorded in body[data-study-status] so that a browser test (and a reader) sees them.
const lfErrors = [];
let lfCount = 0;
window.addEventListener('error', e => { lfErrors.push(String(e.message)); document.body.dataset.studyStatus = 'error: ' + lfErrors.join('; '); });
function lfChart(id, title, xlabel, ylabel, datasets) {
  ++lfCount;
  const div = document.createElement('div'); div.className = 'chart';
  const c = document.createElement('canvas'); c.id = id; div.appendChild(c);
  document.getElementById('charts').appendChild(div);
  new Chart(c, {type: 'scatter', data: {datasets: datasets.map(d => ({label: d.label, data: d.data,
      showLine: !!d.line, borderColor: d.color, backgroundColor: d.color, pointRadius: d.line ? 2 : 4}))},
    options: {animation: false, responsive: true, maintainAspectRatio: false,
      plugins: {title: {display: true, text: title}},
      scales: {x: {title: {display: true, text: xlabel}}, y: {title: {display: true, text: ylabel}}}}});
}
const lfColors = ['#1f77b4', '#d62728', '#2ca02c', '#ff7f0e', '#9467bd', '#8c564b', '#e377c2', '#7f7f7f', '#bcbd22', '#17becf'];
)JS";

const char* SCRIPT_END = R"JS(} catch (e) { lfErrors.push(String(e)); }
document.body.dataset.charts = String(lfCount);
document.body.dataset.studyStatus = lfErrors.length ? 'error: ' + lfErrors.join('; ') : 'ok';
)JS";

}  // namespace

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string o = "\"";
  for (char c : s) o += c == '"' ? std::string("\"\"") : std::string(1, c);
  return o + "\"";
}

void write_optimization_outputs(const std::string& dir_s, const OptimizationSummary& s,
                                const std::vector<OptimizationRecord>& history) {
  const fs::path dir(dir_s);
  const StudyPlan& p = *s.plan;
  // history.csv: one row per evaluation, in order.
  {
    std::ofstream csv(dir / "history.csv");
    csv << "evaluation,stage,folder,status,cached";
    for (const auto& v : p.variables) csv << "," << csv_field(v.key);
    csv << "," << csv_field(p.objective);
    for (const auto& c : p.constraints) csv << "," << csv_field("constraint:" + c.metric);
    csv << ",feasible,best_feasible,wall_seconds,message\n";
    double best = NAN;
    for (std::size_t i = 0; i < history.size(); ++i) {
      const auto& h = history[i];
      if (h.feasible && (std::isnan(best) || (p.maximize ? h.objective > best : h.objective < best))) best = h.objective;
      csv << i + 1 << "," << h.stage << "," << h.point.folder << "," << h.point.status << "," << (h.point.cached ? 1 : 0);
      for (double x : h.x) csv << "," << num(x);
      csv << "," << num(h.objective);
      for (double c : h.constraint_values) csv << "," << num(c);
      csv << "," << (h.feasible ? 1 : 0) << "," << num(best) << "," << num(h.point.wall_seconds) << ","
          << csv_field(h.point.message) << "\n";
    }
  }
  // optimum.json
  {
    std::ofstream js_out(dir / "optimum.json");
    js_out << "{\"feasible\": " << (s.best ? "true" : "false") << ", \"status\": " << js_str(s.status)
           << ", \"method\": " << js_str(s.method) << ", \"evaluations\": " << history.size()
           << ", \"optimizer_evaluations\": " << s.evaluations << ", \"wall_seconds\": " << js(s.wall_seconds)
           << ", \"objective\": " << js_str(p.objective) << ", \"value\": " << js(s.best ? s.best->objective : NAN);
    js_out << ", \"stage\": " << js_str(s.best ? s.best->stage : "") << ", \"folder\": " << js_str(s.best ? s.best->point.folder : "")
           << ", \"x\": {";
    for (std::size_t i = 0; i < p.variables.size(); ++i)
      js_out << (i ? ", " : "") << js_str(p.variables[i].key) << ": " << js(s.best ? s.best->x[i] : NAN);
    js_out << "}, \"constraints\": {";
    for (std::size_t i = 0; i < p.constraints.size(); ++i)
      js_out << (i ? ", " : "") << js_str(p.constraints[i].metric) << ": " << js(s.best ? s.best->constraint_values[i] : NAN);
    js_out << "}}\n";
  }
  // index.html
  copy_chart_js(dir);
  std::string data = "const H = {objective: " + js_str(p.objective) + ", unit: " + js_str(unit_of(p, p.objective)) + ", vars: [";
  for (std::size_t i = 0; i < p.variables.size(); ++i) {
    if (i) data += ",";
    data += js_str(p.variables[i].key);
  }
  data += "], rows: [";
  for (std::size_t i = 0; i < history.size(); ++i) {
    const auto& h = history[i];
    data += fmt::format("{}{{n:{},stage:{},ok:{},feasible:{},f:{},x:[", i ? "," : "", i + 1, js_str(h.stage),
                        h.point.status == "done" ? "true" : "false", h.feasible ? "true" : "false", js(h.objective));
    for (std::size_t k = 0; k < h.x.size(); ++k) {
      if (k) data += ",";
      data += js(h.x[k]);
    }
    data += "]}";
  }
  data += "]};\n";
  const char* script = R"JS(
const feas = H.rows.filter(r => r.feasible && r.f !== null).map(r => ({x: r.n, y: r.f}));
const infeas = H.rows.filter(r => !r.feasible && r.f !== null).map(r => ({x: r.n, y: r.f}));
let best = null; const bestLine = [];
for (const r of H.rows) { if (r.feasible && r.f !== null && (best === null || r.f < best)) best = r.f; if (best !== null) bestLine.push({x: r.n, y: best}); }
lfChart('conv', 'Convergence: ' + H.objective, 'evaluation', H.objective + (H.unit && H.unit !== '-' ? ' (' + H.unit + ')' : ''),
  [{label: 'feasible', data: feas, color: '#1f77b4'}, {label: 'infeasible', data: infeas, color: '#d62728'},
   {label: 'best feasible so far', data: bestLine, line: true, color: '#2ca02c'}]);
H.vars.forEach((v, k) => lfChart('var' + k, 'Variable ' + v, 'evaluation', v,
  [{label: v, data: H.rows.map(r => ({x: r.n, y: r.x[k]})), line: true, color: lfColors[k % lfColors.length]}]));
)JS";
  std::string rows;
  for (std::size_t i = 0; i < history.size(); ++i) {
    const auto& h = history[i];
    rows += fmt::format("<tr><td>{}</td><td class=\"l\">{}</td><td class=\"l\">{}</td><td class=\"l{}\">{}</td>", i + 1, h.stage,
                        folder_link(dir, h.point.folder), h.point.status == "done" ? "" : " fail", h.point.status);
    for (double x : h.x) rows += "<td>" + num(x) + "</td>";
    rows += "<td>" + num(h.objective) + "</td>";
    for (double c : h.constraint_values) rows += "<td>" + num(c) + "</td>";
    rows += fmt::format("<td>{}</td><td class=\"l\">{}</td></tr>\n", h.feasible ? "yes" : "no", html_escape(h.point.message));
  }
  std::string head = "<tr><th>#</th><th>stage</th><th>folder</th><th>status</th>";
  for (const auto& v : p.variables) head += "<th>" + html_escape(v.key) + "</th>";
  head += "<th>" + html_escape(p.objective) + "</th>";
  for (const auto& c : p.constraints) head += "<th>" + html_escape(c.metric) + "</th>";
  head += "<th>feasible</th><th>message</th></tr>\n";
  std::string optimum = s.best ? fmt::format("<p>Optimum ({} stage, folder {}): {} = <b>{:.6g}</b>", s.best->stage,
                                             html_escape(s.best->point.folder), html_escape(p.objective), s.best->objective)
                               : "<p class=\"fail\">No feasible point was found: " + html_escape(infeasibility_summary(p, history));
  if (s.best)
    for (std::size_t i = 0; i < p.variables.size(); ++i) optimum += fmt::format(", {} = {:.6g}", html_escape(p.variables[i].key), s.best->x[i]);
  const auto cached = std::count_if(history.begin(), history.end(), [](const OptimizationRecord& h) { return h.point.cached; });
  optimum += fmt::format(". {}; NLopt: {}; {} evaluations ({} run, {} from the study folder's cache) in {}.</p>\n",
                         html_escape(s.method), html_escape(s.status), history.size(), history.size() - cached, cached, wall_text(s.wall_seconds));
  // The optimum's own report: a link, and its formed-part images where the report has them.
  if (s.best) {
    const fs::path rep = dir / s.best->point.folder / "report";
    if (fs::exists(rep / "index.html")) {
      optimum += fmt::format("<h2>The optimum</h2>\n<p>Its run's report: <a id=\"best-report\" href=\"{0}/report/index.html\">{0}/report/index.html</a></p>\n<div class=\"best\">",
                             html_escape(s.best->point.folder));
      for (const char* img : {"thickness.png", "fill.png", "contact.png", "wft_shear.png"})
        if (fs::exists(rep / img))
          optimum += fmt::format("<figure><img src=\"{0}/report/{1}\" alt=\"{1}\" style=\"max-width:560px\"><figcaption>{1}</figcaption></figure>",
                                 html_escape(s.best->point.folder), img);
      optimum += "</div>\n";
    } else {
      optimum += fmt::format("<p>The optimum's run is in {}/ (no report: the plan's [study] report = true writes one for each evaluation).</p>\n",
                             html_escape(s.best->point.folder));
    }
  }
  std::ofstream html(dir / "index.html");
  html << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>Optimization: " << html_escape(p.plan_file)
       << "</title><style>" << PAGE_STYLE << "</style><script src=\"chart.umd.min.js\"></script></head><body>\n"
       << "<h1>Optimization</h1>\n<p>Plan " << html_escape(p.plan_file) << ", base case " << html_escape(p.case_file) << ": "
       << (p.maximize ? "maximize " : "minimize ") << html_escape(p.objective) << "</p>\n"
       << optimum << "<div id=\"charts\" class=\"charts\"></div>\n<h2>History</h2>\n<table>\n" << head << rows
       << "</table>\n<script>\n" << CHART_HELPER << data << "try {\n" << script << SCRIPT_END << "</script>\n</body></html>\n";
}

std::vector<std::string> default_doe_columns(const StudyPlan& p) {
  if (!p.columns.empty()) return p.columns;
  std::vector<std::string> c = {"fill", "unfilled_regions", "charge_area", "charge_mass", "overflow_fraction",
                                "max_press_force", "max_shear", "wrinkling", "alignment", "min_quality", "feasible"};
  for (const auto& r : p.thresholds.regions) c.push_back("alignment." + r.name);
  return c;
}

void write_doe_outputs(const std::string& dir_s, const DoeSummary& s) {
  const fs::path dir(dir_s);
  const StudyPlan& p = *s.plan;
  const auto& pts = *s.points;
  const auto& res = *s.results;
  const auto catalog = reports::metric_catalog(p.thresholds);
  // summary.csv: case, status, factors (as set), every metric, message.
  {
    std::ofstream csv(dir / "summary.csv");
    csv << "case,status";
    for (const auto& v : p.variables) csv << "," << csv_field(v.key);
    for (const auto& m : catalog) csv << "," << csv_field(m.name);
    csv << ",wall_seconds,message\n";
    for (std::size_t i = 0; i < res.size(); ++i) {
      csv << res[i].folder << "," << res[i].status;
      for (const auto& set : pts[i].sets)
        if (std::any_of(p.variables.begin(), p.variables.end(), [&](const StudyVariable& v) { return set.rfind(v.key + "=", 0) == 0; })) {
          std::string val = set.substr(set.find('=') + 1);
          if (val.size() >= 2 && val.front() == '"') val = val.substr(1, val.size() - 2);
          csv << "," << csv_field(val);
        }
      for (const auto& m : catalog) {
        const auto it = res[i].metrics.find(m.name);
        csv << "," << (it == res[i].metrics.end() ? "" : num(it->second));
      }
      csv << "," << num(res[i].wall_seconds) << "," << csv_field(res[i].message) << "\n";
    }
  }
  // summary.h5
  {
    std::vector<reports::TableColumn> cols;
    reports::TableColumn c_case{"case", {}, {}, "", "case folder"}, c_status{"status", {}, {}, "", "done or failed"},
        c_msg{"message", {}, {}, "", "why the case failed"};
    for (const auto& r : res) c_case.text.push_back(r.folder), c_status.text.push_back(r.status), c_msg.text.push_back(r.message.empty() ? "-" : r.message);
    cols.push_back(c_case);
    cols.push_back(c_status);
    for (std::size_t k = 0; k < p.variables.size(); ++k) {
      reports::TableColumn c{p.variables[k].key, {}, {}, "", "factor (case key)"};
      if (p.variables[k].numeric) {
        for (const auto& pt : pts) c.numbers.push_back(pt.value[k]);
      } else {
        for (const auto& pt : pts) {
          std::string v = pt.sets[0];
          for (const auto& set : pt.sets)
            if (set.rfind(p.variables[k].key + "=", 0) == 0) v = set.substr(set.find('=') + 1);
          c.text.push_back(v);
        }
      }
      cols.push_back(std::move(c));
    }
    for (const auto& m : catalog) {
      reports::TableColumn c{m.name, {}, {}, m.unit, m.doc};
      for (const auto& r : res) {
        const auto it = r.metrics.find(m.name);
        c.numbers.push_back(it == r.metrics.end() ? NAN : it->second);
      }
      cols.push_back(std::move(c));
    }
    reports::TableColumn c_wall{"wall_seconds", {}, {}, "s", "run time of the case"};
    for (const auto& r : res) c_wall.numbers.push_back(r.wall_seconds);
    cols.push_back(c_wall);
    cols.push_back(c_msg);
    std::string factors;
    for (const auto& v : p.variables) factors += (factors.empty() ? "" : ",") + v.key;
    reports::write_table_h5((dir / "summary.h5").string(), cols,
                            {{"plan", p.plan_file}, {"case", p.case_file}, {"design", p.design}, {"factors", factors},
                             {"cases", std::to_string(res.size())}});
  }
  // index.html: summary table, main effects and scatter plots.
  copy_chart_js(dir);
  const auto shown = default_doe_columns(p);
  std::string data = "const D = {factors: [";
  for (std::size_t k = 0; k < p.variables.size(); ++k) {
    const auto& v = p.variables[k];
    data += fmt::format("{}{{name:{},numeric:{},levels:[", k ? "," : "", js_str(v.key), v.numeric ? "true" : "false");
    for (std::size_t i = 0; i < v.levels.size(); ++i) {
      if (i) data += ",";
      data += js_str(v.levels[i]);
    }
    data += fmt::format("],lo:{},hi:{}}}", js(v.lower), js(v.upper));
  }
  data += "], metrics: [";
  for (std::size_t m = 0; m < shown.size(); ++m) {
    if (m) data += ",";
    data += js_str(shown[m]);
  }
  data += "], rows: [";
  for (std::size_t i = 0; i < res.size(); ++i) {
    data += fmt::format("{}{{ok:{},x:[", i ? "," : "", res[i].status == "done" ? "true" : "false");
    for (std::size_t k = 0; k < p.variables.size(); ++k) {
      double x = pts[i].value[k];
      if (!p.variables[k].numeric) {
        for (const auto& set : pts[i].sets)
          if (set.rfind(p.variables[k].key + "=", 0) == 0) {
            const std::string val = set.substr(set.find('=') + 1);
            const auto& lv = p.variables[k].levels;
            x = static_cast<double>(std::find(lv.begin(), lv.end(), val) - lv.begin());
          }
      }
      if (k) data += ",";
      data += js(x);
    }
    data += "],m:[";
    for (std::size_t m = 0; m < shown.size(); ++m) {
      const auto it = res[i].metrics.find(shown[m]);
      if (m) data += ",";
      data += js(it == res[i].metrics.end() ? NAN : it->second);
    }
    data += "]}";
  }
  data += "]};\n";
  // Main effect of factor k on metric m: the mean of m over the cases at each level (factorial)
  // or in each of B equal-width bins of the factor's range (lhs, sobol), on a normalized axis.
  const char* script = R"JS(
const ok = D.rows.filter(r => r.ok);
D.metrics.forEach((mname, m) => {
  const sets = D.factors.map((f, k) => {
    const xs = ok.map(r => r.x[k]);
    let keys, pos;
    if (f.levels.length > 0 && (f.numeric ? xs.every(x => f.levels.map(Number).includes(x)) : true)) {
      keys = f.levels.map((l, i) => f.numeric ? Number(l) : i);
      pos = keys.map((_, i) => keys.length > 1 ? i / (keys.length - 1) : 0.5);
    } else {
      const B = Math.max(2, Math.min(5, Math.floor(ok.length / 3)));
      keys = Array.from({length: B}, (_, i) => i); pos = keys.map(i => (i + 0.5) / B);
    }
    const pts = keys.map((key, i) => {
      const sel = ok.filter(r => {
        if (f.levels.length > 0 && (f.numeric ? f.levels.map(Number).includes(r.x[k]) : true)) return r.x[k] === key;
        const u = (r.x[k] - f.lo) / (f.hi - f.lo), B = keys.length;
        return Math.min(B - 1, Math.floor(u * B)) === key;
      }).map(r => r.m[m]).filter(v => v !== null);
      return sel.length ? {x: pos[i], y: sel.reduce((a, b) => a + b, 0) / sel.length} : null;
    }).filter(p => p);
    return {label: f.name, data: pts, line: true, color: lfColors[k % lfColors.length]};
  });
  lfChart('me' + m, 'Main effects on ' + mname, 'factor, normalized to its levels or range (0 to 1)', 'mean ' + mname, sets);
});
D.metrics.forEach((mname, m) => D.factors.forEach((f, k) => {
  lfChart('sc' + m + '_' + k, mname + ' against ' + f.name, f.name + (f.numeric ? '' : ' (level index)'), mname,
    [{label: 'cases', data: ok.filter(r => r.m[m] !== null).map(r => ({x: r.x[k], y: r.m[m]})), color: lfColors[k % lfColors.length]}]);
}));
)JS";
  // Parallel coordinates (a canvas, one polyline per done case over the factors and the shown
  // metrics, each axis from its smallest to its largest value, coloured by the first metric)
  // and a sortable cases table (click a heading; #selftest sorts by the first metric and
  // checks the order: body[data-sort-check]).
  const char* extra = R"JS(
(function () {
  const cv = document.getElementById('parallel'), g = cv.getContext('2d');
  // Axes where every done case has a value (a metric not applicable to the case, such as the
  // WFT shear angle without a woven layer, is left out).
  const has = a => ok.every(r => a.v(r) !== null && isFinite(a.v(r)));
  const factorAxes = D.factors.map((f, k) => ({name: f.name, v: r => r.x[k]})).filter(has);
  const metricAxes = D.metrics.map((m, k) => ({name: m, v: r => r.m[k]})).filter(has);
  const axes = factorAxes.concat(metricAxes), rows = ok;
  const W = cv.width, H = cv.height, L = 60, R = 60, T = 50, B = 40, dx = axes.length > 1 ? (W - L - R) / (axes.length - 1) : 0;
  const lim = axes.map(a => { const v = rows.map(a.v); return [Math.min(...v), Math.max(...v)]; });
  const y = (k, v) => { const [lo, hi] = lim[k]; return H - B - (hi > lo ? (v - lo) / (hi - lo) : 0.5) * (H - T - B); };
  const first = metricAxes.length ? metricAxes[0] : null, c0 = first ? lim[factorAxes.length] : [0, 1];
  g.fillStyle = '#fff'; g.fillRect(0, 0, W, H); g.lineWidth = 1.5;
  rows.forEach(r => {
    const u = first && c0[1] > c0[0] ? (first.v(r) - c0[0]) / (c0[1] - c0[0]) : 0.5;
    g.strokeStyle = 'rgb(' + Math.round(40 + 200 * u) + ',60,' + Math.round(240 - 200 * u) + ')';
    g.beginPath();
    axes.forEach((a, k) => { const px = L + k * dx, py = y(k, a.v(r)); k ? g.lineTo(px, py) : g.moveTo(px, py); });
    g.stroke();
  });
  g.strokeStyle = '#000'; g.fillStyle = '#000'; g.font = '12px sans-serif'; g.textAlign = 'center';
  axes.forEach((a, k) => {
    const px = L + k * dx;
    g.beginPath(); g.moveTo(px, T); g.lineTo(px, H - B); g.stroke();
    g.fillText(a.name, px, T - 28 + (k % 2) * 14);
    g.fillText(Number(lim[k][1].toPrecision(3)), px, T - 4);
    g.fillText(Number(lim[k][0].toPrecision(3)), px, H - B + 16);
  });
  document.body.dataset.parallel = String(rows.length);
  const table = document.getElementById('cases'), heads = table.querySelectorAll('th');
  const sortBy = (col, dir) => {
    const body = Array.from(table.querySelectorAll('tr')).slice(1);
    const key = tr => { const t = tr.children[col].textContent, v = Number(t); return t !== '' && isFinite(v) ? v : t; };
    body.sort((a, b) => { const ka = key(a), kb = key(b);
      if (typeof ka === typeof kb) return (ka < kb ? -1 : ka > kb ? 1 : 0) * dir;
      return (typeof ka === 'number' ? -1 : 1) * dir; });
    body.forEach(tr => table.appendChild(tr));
  };
  heads.forEach((th, col) => { th.style.cursor = 'pointer'; th.title = 'sort';
    th.addEventListener('click', () => { const dir = th.dataset.dir === '1' ? -1 : 1; th.dataset.dir = String(dir); sortBy(col, dir); }); });
  if (/selftest/.test(location.hash) && D.metrics.length) {
    const col = 2 + D.factors.length;
    heads[col].click();
    const v = Array.from(table.querySelectorAll('tr')).slice(1).map(tr => tr.children[col].textContent).filter(t => t !== '').map(Number);
    document.body.dataset.sortCheck = v.every((x, i) => i === 0 || v[i - 1] <= x) && v.length > 1 ? 'ok' : 'bad: ' + v.join(' ');
  }
})();
)JS";
  std::string head = "<tr><th>case</th><th>status</th>";
  for (const auto& v : p.variables) head += "<th>" + html_escape(v.key) + "</th>";
  for (const auto& m : shown) head += "<th>" + html_escape(m) + "</th>";
  head += "<th class=\"l\">message</th></tr>\n";
  std::string rows;
  for (std::size_t i = 0; i < res.size(); ++i) {
    // The case's own report, where the plan asked for one ([output] report = true).
    const std::string name = folder_link(dir, res[i].folder);
    rows += fmt::format("<tr><td class=\"l\">{}</td><td class=\"l{}\">{}</td>", name, res[i].status == "done" ? "" : " fail", res[i].status);
    for (const auto& set : pts[i].sets)
      if (std::any_of(p.variables.begin(), p.variables.end(), [&](const StudyVariable& v) { return set.rfind(v.key + "=", 0) == 0; }))
        rows += "<td>" + html_escape(set.substr(set.find('=') + 1)) + "</td>";
    for (const auto& m : shown) {
      const auto it = res[i].metrics.find(m);
      rows += "<td>" + (it == res[i].metrics.end() ? std::string() : num(it->second)) + "</td>";
    }
    rows += "<td class=\"l\">" + html_escape(res[i].message) + "</td></tr>\n";
  }
  const auto failed = std::count_if(res.begin(), res.end(), [](const PointResult& r) { return r.status != "done" && r.status != "not run"; });
  const auto not_run = std::count_if(res.begin(), res.end(), [](const PointResult& r) { return r.status == "not run"; });
  std::ofstream html(dir / "index.html");
  html << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>DOE: " << html_escape(p.plan_file)
       << "</title><style>" << PAGE_STYLE << "</style><script src=\"chart.umd.min.js\"></script></head><body>\n"
       << "<h1>Design of experiments</h1>\n<p>Plan " << html_escape(p.plan_file) << ", base case " << html_escape(p.case_file)
       << ": " << p.design << " design, " << res.size() << " cases (" << res.size() - failed - not_run << " done, " << failed
       << " failed" << (not_run ? fmt::format(", {} not run", not_run) : "") << "), " << wall_text(s.wall_seconds) << (s.ranks > 1 ? fmt::format(" on {} MPI ranks", s.ranks) : "")
       << ". Every metric of every case: summary.csv, summary.h5.</p>\n"
       << "<h2>Parallel coordinates</h2>\n<p>One line per done case through its factors and metrics, each axis from its "
          "smallest to its largest value; coloured by the first metric shown (blue low, red high); a metric without a value in some case is left out.</p>\n"
       << "<canvas id=\"parallel\" width=\"1150\" height=\"380\"></canvas>\n<div id=\"charts\" class=\"charts\"></div>\n"
       << "<h2>Cases</h2>\n<p>Click a heading to sort; a case name links to its own report where the plan wrote one.</p>\n"
       << "<table id=\"cases\">\n" << head << rows << "</table>\n<script>\n" << CHART_HELPER << data << "try {\n" << script << extra
       << SCRIPT_END << "</script>\n</body></html>\n";
}

std::string infeasibility_summary(const StudyPlan& p, const std::vector<OptimizationRecord>& history) {
  std::size_t done = 0;
  for (const auto& h : history) done += h.point.status == "done" ? 1 : 0;
  std::string out = fmt::format("{} evaluation{}, {} finished, {} failed", history.size(), history.size() == 1 ? "" : "s", done, history.size() - done);
  const auto range = [&](auto value) {
    double lo = INFINITY, hi = -INFINITY;
    for (const auto& h : history) {
      if (h.point.status != "done") continue;
      const double v = value(h);
      if (!std::isfinite(v)) continue;
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
    return std::pair{lo, hi};
  };
  for (std::size_t i = 0; i < p.constraints.size(); ++i) {
    const StudyConstraint& c = p.constraints[i];
    const auto [lo, hi] = range([&](const OptimizationRecord& h) { return h.constraint_values[i]; });
    std::size_t met = 0;
    for (const auto& h : history) {
      const double v = h.constraint_values.size() > i ? h.constraint_values[i] : NAN;
      met += h.point.status == "done" && v >= c.min && v <= c.max ? 1 : 0;
    }
    std::string bound;
    if (c.min > -1e300) bound += fmt::format(" >= {:.4g}", c.min);
    if (c.max < 1e300) bound += fmt::format("{} <= {:.4g}", bound.empty() ? "" : " and", c.max);
    out += fmt::format("; {}{}: ", c.metric, bound);
    out += std::isfinite(lo) ? fmt::format("{:.3g} to {:.3g}, met by {} of {}", lo, hi, met, done) : "no value";
  }
  const auto [g0, g1] = range([](const OptimizationRecord& h) {
    const auto it = h.point.metrics.find("final_gap");
    return it == h.point.metrics.end() ? NAN : it->second;
  });
  if (std::isfinite(g0)) out += fmt::format("; gap reached {:.3g} to {:.3g} mm", g0, g1);
  return out;
}

}  // namespace lamiflow::study
