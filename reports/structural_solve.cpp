/// \file structural_solve.cpp
/// See structural_solve.hpp; reports/README.md "Structural load case".
#include "reports/structural_solve.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include <vtkCellData.h>
#include <vtkDataArray.h>
#include <vtkPointData.h>
#include <vtkSmartPointer.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLUnstructuredGridReader.h>

#include "reports/file_io.hpp"
#include "reports/metrics.hpp"
#include "reports/results_file.hpp"
#include "reports/vtk_export.hpp"

#ifndef LAMIFLOW_CCX_DEFAULT
#define LAMIFLOW_CCX_DEFAULT ""
#endif

namespace lamiflow::reports {
namespace fs = std::filesystem;
namespace {


const char* const SET_NAMES[6] = {"xmin", "xmax", "ymin", "ymax", "zmin", "zmax"};

int set_index(const std::string& set, const std::string& key) {
  for (int k = 0; k < 6; ++k)
    if (set == SET_NAMES[k]) return k;
  throw std::invalid_argument(fmt::format("{} = \"{}\" (admissible: {})", key, set, fmt::join(SET_NAMES, ", ")));
}

/// Node-set lines of Abaqus (16 ids per line, ids 1-based).
std::string nset(const std::string& name, const std::vector<std::size_t>& nodes) {
  std::string s = "*NSET, NSET=" + name + "\n";
  for (std::size_t k = 0; k < nodes.size(); ++k) s += fmt::format("{}{}", nodes[k] + 1, (k + 1) % 16 && k + 1 < nodes.size() ? ", " : "\n");
  return s;
}

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char ch : s) q += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
  return q + "'";
}

/// ccx's error lines (*ERROR and the line after it, blanks collapsed), each distinct one once
/// up to 4 with the count of the others, or the log's last lines.
std::string ccx_errors(const std::string& log) {
  std::istringstream in(log);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  std::vector<std::string> err;
  std::size_t more = 0;
  std::set<std::string> seen;
  for (std::size_t i = 0; i < lines.size(); ++i)
    if (lines[i].find("ERROR") != std::string::npos) {
      std::string e = lines[i];
      if (i + 1 < lines.size() && !lines[i + 1].empty() && lines[i + 1].find("ERROR") == std::string::npos) e += " " + lines[i + 1];
      std::string c;
      for (char ch : e)
        if (!(ch == ' ' && (c.empty() || c.back() == ' '))) c += ch;
      while (!c.empty() && c.back() == ' ') c.pop_back();
      if (!seen.insert(c).second) continue;
      if (err.size() < 4) err.push_back(c);
      else ++more;
    }
  if (err.empty())
    for (std::size_t i = lines.size() > 3 ? lines.size() - 3 : 0; i < lines.size(); ++i) err.push_back(lines[i]);
  std::string s;
  for (const auto& e : err) s += (s.empty() ? "" : "; ") + e;
  if (more) s += fmt::format("; and {} more distinct error lines (ccx.log)", more);
  return s;
}

double von_mises(const double s[6]) {  // 11, 22, 33, 12, 13, 23
  const double d1 = s[0] - s[1], d2 = s[1] - s[2], d3 = s[2] - s[0];
  return std::sqrt(0.5 * (d1 * d1 + d2 * d2 + d3 * d3) + 3.0 * (s[3] * s[3] + s[4] * s[4] + s[5] * s[5]));
}

std::string stamp_of(const std::string& results) {
  std::error_code ec;
  const auto size = fs::file_size(results, ec);
  const auto t = fs::last_write_time(results, ec);
  return fmt::format("{}:{}", ec ? 0 : size, ec ? 0 : t.time_since_epoch().count());
}

}  // namespace

std::string ccx_program() {
  if (const char* e = std::getenv("LAMIFLOW_CCX"); e && *e) return e;
  const std::string configured = LAMIFLOW_CCX_DEFAULT;
  return configured.empty() ? std::string("ccx") : configured;
}

std::vector<std::size_t> bbox_face_nodes(const std::vector<double>& x, const std::string& set, double tol, const std::string& key) {
  const int k = set_index(set, key), d = k / 2;
  const bool hi = k % 2;
  const std::size_t n = x.size() / 3;
  double v = hi ? -std::numeric_limits<double>::infinity() : std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < n; ++i) v = hi ? std::max(v, x[3 * i + d]) : std::min(v, x[3 * i + d]);
  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < n; ++i)
    if (std::abs(x[3 * i + d] - v) <= tol) out.push_back(i);
  return out;
}

int abaqus_hex_face(const int face[4]) {
  // C3D8 faces (Abaqus and CalculiX), 0-based nodes: 1-2-3-4, 5-8-7-6, 1-5-6-2, 2-6-7-3, 3-7-8-4, 4-8-5-1.
  static const int F[6][4] = {{0, 1, 2, 3}, {4, 7, 6, 5}, {0, 4, 5, 1}, {1, 5, 6, 2}, {2, 6, 7, 3}, {3, 7, 4, 0}};
  const std::set<int> want(face, face + 4);
  for (int k = 0; k < 6; ++k)
    if (std::set<int>(F[k], F[k] + 4) == want) return k + 1;
  return 0;
}

std::vector<std::vector<std::vector<double>>> ccx_dat_blocks(const std::string& dat, const std::vector<std::string>& whats) {
  std::ifstream in(dat);
  std::string line;
  std::vector<std::vector<std::vector<double>>> blocks(whats.size());
  std::size_t on = whats.size();  // the block being read; whats.size(): none
  while (std::getline(in, line)) {
    bool header = false;
    for (std::size_t b = 0; b < whats.size() && !header; ++b)
      if (line.find(whats[b]) != std::string::npos) {
        on = b;
        blocks[b].clear();
        header = true;
      }
    if (header || on == whats.size()) continue;
    std::istringstream ss(line);
    std::vector<double> v;
    for (double x; ss >> x;) v.push_back(x);
    if (v.empty()) {
      if (!blocks[on].empty()) on = whats.size();
      continue;
    }
    blocks[on].push_back(std::move(v));
  }
  return blocks;
}

std::vector<std::vector<double>> ccx_dat_block(const std::string& dat, const std::string& what) {
  return std::move(ccx_dat_blocks(dat, {what})[0]);
}

StructuralSolution solve_structure(const std::string& results, const std::string& dir_name, const StructuralExportOptions& eo,
                                   const StructuralLoad& load) {
  using Clock = std::chrono::steady_clock;
  const auto t_start = Clock::now();
  const auto since = [](Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); };
  const bool has_force = load.force[0] != 0.0 || load.force[1] != 0.0 || load.force[2] != 0.0;
  if (!(load.tolerance >= 0.0 && std::isfinite(load.tolerance)))
    throw std::invalid_argument(fmt::format("structure.load.tolerance = {} (admissible: [0, inf) mm)", load.tolerance));
  if (load.pressure_on != "top" && load.pressure_on != "bottom")
    throw std::invalid_argument(fmt::format("structure.load.pressure_on = \"{}\" (admissible: top, bottom)", load.pressure_on));

  const fs::path dir(dir_name);
  fs::create_directories(dir);
  for (const char* f : {"part.dat", "part.frd", "part.sta", "part.cvg", "structure.vtu", "structure.json"}) {
    std::error_code ec;
    fs::remove(dir / f, ec);  // nothing of an earlier solve is taken for this one's
  }
  StructuralSolution s;
  s.ccx = ccx_program();
  // One read of the frame: the part for the deck, the context for the skins and layers.
  const ResultsReader r(results);
  const RunContext c = make_run_context(r);
  const FormedPart part = read_formed_part(r, c, results, eo);
  const StructuralExportSummary ex = write_formed_part(part, (dir / "model.inp").string(), "abaqus");
  s.frame = ex.frame;
  s.time = ex.time;
  s.nodes = ex.nodes;
  s.elements = ex.elements;
  s.inverted = ex.inverted;
  const std::vector<double>& x = part.x;

  std::string deck = fmt::format("** lamiflow structure: [structure.load] on frame {} (t = {:.6g} s) of the molding run\n", s.frame, s.time);
  deck += "*INCLUDE, INPUT=model.inp\n";
  std::string bc = "*BOUNDARY\n";
  {
    std::set<std::size_t> clamped;
    for (const std::string& set : load.clamp) {
      const auto nodes = bbox_face_nodes(x, set, load.tolerance, "structure.load.clamp");
      clamped.insert(nodes.begin(), nodes.end());
    }
    s.clamped_nodes = clamped.size();
    if (!clamped.empty()) {
      deck += nset("LCLAMP", std::vector<std::size_t>(clamped.begin(), clamped.end()));
      bc += "LCLAMP, 1, 3, 0.\n";
    }
    std::set<std::size_t> all_sym;
    for (int d = 0; d < 3; ++d) {
      std::set<std::size_t> sym;
      for (const std::string& set : load.symmetry) {
        if (set_index(set, "structure.load.symmetry") / 2 != d) continue;
        const auto nodes = bbox_face_nodes(x, set, load.tolerance, "structure.load.symmetry");
        sym.insert(nodes.begin(), nodes.end());
      }
      if (sym.empty()) continue;
      all_sym.insert(sym.begin(), sym.end());
      const std::string name = fmt::format("LSYM{}", "XYZ"[d]);
      deck += nset(name, std::vector<std::size_t>(sym.begin(), sym.end()));
      bc += fmt::format("{}, {}, {}, 0.\n", name, d + 1, d + 1);
    }
    s.symmetry_nodes = all_sym.size();
  }
  std::string loads;
  std::vector<std::size_t> loaded;
  if (has_force) {
    loaded = bbox_face_nodes(x, load.force_on, load.tolerance, "structure.load.force_on");
    if (loaded.empty()) throw std::invalid_argument(fmt::format("structure.load.force_on = \"{}\": no node", load.force_on));
    s.loaded_nodes = loaded.size();
    deck += nset("LFORCE", loaded);
    loads += "*CLOAD\n";
    for (int d = 0; d < 3; ++d) {
      if (load.force[d] == 0.0) continue;
      const double per = load.force[d] / static_cast<double>(loaded.size());
      loads += fmt::format("LFORCE, {}, {:.12g}\n", d + 1, per);
      s.force_applied[d] = per * static_cast<double>(loaded.size());
    }
  }
  if (load.pressure != 0.0) {
    const int skin = load.pressure_on == "top" ? 1 : -1;
    loads += "*DLOAD\n";
    for (std::size_t i = 0; i < c.topo.boundary_element.size(); ++i) {
      if (c.topo.boundary_skin[i] != skin) continue;
      const std::int64_t e = c.topo.boundary_element[i];
      const int* lf = HEX_FACES[c.topo.boundary_face[i]];
      loads += fmt::format("{}, P{}, {:.12g}\n", e + 1, abaqus_hex_face(lf), load.pressure);
      ++s.pressure_faces;
      // the face's area on the frame: half the norm of the cross product of its diagonals
      const auto P = [&](int a) { return &x[3 * static_cast<std::size_t>(c.hexahedra[8 * e + lf[a]])]; };
      double d1[3], d2[3];
      for (int k = 0; k < 3; ++k) d1[k] = P(2)[k] - P(0)[k], d2[k] = P(3)[k] - P(1)[k];
      const double cx = d1[1] * d2[2] - d1[2] * d2[1], cy = d1[2] * d2[0] - d1[0] * d2[2], cz = d1[0] * d2[1] - d1[1] * d2[0];
      s.pressure_area += 0.5 * std::sqrt(cx * cx + cy * cy + cz * cz);
    }
    if (s.pressure_faces == 0) throw std::invalid_argument(fmt::format("structure.load.pressure_on = \"{}\": the part has no such skin", load.pressure_on));
  }
  s.load_text = fmt::format("clamped: [{}]; symmetry: [{}]", fmt::join(load.clamp, ", "), fmt::join(load.symmetry, ", "));
  if (has_force) s.load_text += fmt::format("; force [{:.6g}, {:.6g}, {:.6g}] N on {} ({} nodes)", load.force[0], load.force[1], load.force[2], load.force_on, s.loaded_nodes);
  if (load.pressure != 0.0) s.load_text += fmt::format("; pressure {:.6g} MPa on the {} skin ({} faces, {:.6g} mm^2)", load.pressure, load.pressure_on, s.pressure_faces, s.pressure_area);
  s.load_text += fmt::format("; sets within {:.3g} mm of the bounding box", load.tolerance);
  deck += bc + "*STEP\n*STATIC\n" + loads + "*NODE PRINT, NSET=NALL\nU\n*EL PRINT, ELSET=EALL\nS\n*END STEP\n";
  write_file_atomic((dir / "part.inp").string(), deck);

  // ccx, in the folder (it writes part.dat, part.frd, part.sta there).
  const auto t_ccx = Clock::now();
  const std::string cmd = "cd " + shell_quote(dir.string()) + " && " + shell_quote(s.ccx) + " -i part > ccx.log 2>&1";
  const int st = std::system(cmd.c_str());
  s.ccx_seconds = since(t_ccx);
  std::string log;
  {
    std::ifstream in(dir / "ccx.log");
    std::stringstream ss;
    ss << in.rdbuf();
    log = ss.str();
  }
  const int rc = st == -1 ? -1 : WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  const bool error_in_log = log.find("*ERROR") != std::string::npos;
  if (rc == 127 || (rc != 0 && log.find("not found") != std::string::npos && log.size() < 400)) {
    s.why = fmt::format("CalculiX ({}) could not be run: {} (install the Debian package calculix-ccx, or set LAMIFLOW_CCX)", s.ccx,
                        ccx_errors(log));
  } else if (rc != 0 || error_in_log) {
    s.why = fmt::format("CalculiX refused the deck (exit {}): {}", rc, ccx_errors(log));
  } else {
    const auto blocks = ccx_dat_blocks((dir / "part.dat").string(), {"displacements", "stresses"});
    const auto &u = blocks[0], &sig = blocks[1];
    if (u.size() != s.nodes || sig.empty()) {
      s.why = fmt::format("part.dat has {} displacement rows for {} nodes and {} stress rows", u.size(), s.nodes, sig.size());
    } else {
      s.displacement.assign(3 * s.nodes, NaN);
      for (const auto& row : u) {
        const auto i = static_cast<std::size_t>(row.at(0)) - 1;
        if (i < s.nodes && row.size() >= 4)
          for (int d = 0; d < 3; ++d) s.displacement[3 * i + d] = row[1 + d];
      }
      std::vector<double> mean(6 * s.elements, 0.0);
      std::vector<int> count(s.elements, 0);
      for (const auto& row : sig) {
        if (row.size() < 8) continue;
        const auto e = static_cast<std::size_t>(row[0]) - 1;
        if (e >= s.elements) continue;
        for (int k = 0; k < 6; ++k) mean[6 * e + k] += row[2 + k];
        ++count[e];
      }
      s.von_mises.assign(s.elements, NaN);
      s.layer_max_von_mises.assign(c.info.layers.empty() ? 1 : c.info.layers.size(), 0.0);
      for (std::size_t e = 0; e < s.elements; ++e) {
        if (!count[e]) continue;
        double m[6];
        for (int k = 0; k < 6; ++k) m[k] = mean[6 * e + k] / count[e];
        s.von_mises[e] = von_mises(m);
        if (s.von_mises[e] > s.max_von_mises) s.max_von_mises = s.von_mises[e], s.max_von_mises_element = e;
        const auto l = static_cast<std::size_t>(std::max(0, c.layer[e]));
        if (l >= s.layer_max_von_mises.size()) s.layer_max_von_mises.resize(l + 1, 0.0);
        s.layer_max_von_mises[l] = std::max(s.layer_max_von_mises[l], s.von_mises[e]);
      }
      std::vector<double> umag(s.nodes);
      for (std::size_t i = 0; i < s.nodes; ++i) {
        const double* d = &s.displacement[3 * i];
        umag[i] = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        if (umag[i] > s.max_displacement) s.max_displacement = umag[i], s.max_displacement_node = i;
      }
      s.load_point_displacement = NaN;
      if (has_force) {
        const double fn = std::sqrt(s.force_applied[0] * s.force_applied[0] + s.force_applied[1] * s.force_applied[1] +
                                    s.force_applied[2] * s.force_applied[2]);
        double sum = 0;
        for (std::size_t i : loaded)
          for (int d = 0; d < 3; ++d) sum += s.displacement[3 * i + d] * s.force_applied[d] / fn;
        s.load_point_displacement = sum / static_cast<double>(loaded.size());
      }
      s.solved = true;
      write_mesh_vtu((dir / "structure.vtu").string(), x, c.hexahedra, 8, {{"layer", c.layer}, {"material", c.material}},
                     {{"displacement", 3, true, s.displacement}, {"displacement_magnitude", 1, true, umag}, {"von_mises", 1, false, s.von_mises}});
    }
  }
  s.seconds = since(t_start);
  s.results_stamp = stamp_of(results);
  write_file_atomic((dir / "structure.json").string(), s.json());
  return s;
}

std::string StructuralSolution::json() const {
  nlohmann::json j;
  const auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); };
  j["solved"] = solved;
  j["why"] = why;
  j["frame"] = frame;
  j["load"] = load_text;
  j["time"] = time;
  j["nodes"] = nodes;
  j["elements"] = elements;
  j["inverted"] = inverted;
  j["clamped_nodes"] = clamped_nodes;
  j["symmetry_nodes"] = symmetry_nodes;
  j["loaded_nodes"] = loaded_nodes;
  j["pressure_faces"] = pressure_faces;
  j["pressure_area"] = pressure_area;
  j["force_applied"] = {force_applied[0], force_applied[1], force_applied[2]};
  j["max_displacement"] = num(max_displacement);
  j["max_displacement_node"] = max_displacement_node;
  j["load_point_displacement"] = num(load_point_displacement);
  j["max_von_mises"] = num(max_von_mises);
  j["max_von_mises_element"] = max_von_mises_element;
  j["layer_max_von_mises"] = layer_max_von_mises;
  j["ccx"] = ccx;
  j["results_stamp"] = results_stamp;
  j["ccx_seconds"] = ccx_seconds;
  j["seconds"] = seconds;
  return j.dump(1) + "\n";
}

std::string StructuralSolution::text() const {
  std::string t = fmt::format("structure: frame {} (t = {:.6g} s), {} nodes, {} elements{}\n", frame, time, nodes, elements,
                              inverted ? fmt::format(", {} with an inverted corner", inverted) : std::string());
  t += fmt::format("  supports: {} clamped nodes, {} symmetry nodes; load: {} nodes with [{:.6g}, {:.6g}, {:.6g}] N, {} faces under pressure ({:.6g} mm^2)\n",
                   clamped_nodes, symmetry_nodes, loaded_nodes, force_applied[0], force_applied[1], force_applied[2], pressure_faces,
                   pressure_area);
  if (!solved) return t + "  not solved: " + why + "\n";
  t += fmt::format("  max |u| {:.6g} mm (node {}), {}max von Mises {:.6g} MPa (element {}); CalculiX {:.2f} s\n", max_displacement,
                   max_displacement_node + 1,
                   std::isfinite(load_point_displacement) ? fmt::format("load point u {:.6g} mm, ", load_point_displacement) : std::string(),
                   max_von_mises, max_von_mises_element + 1, ccx_seconds);
  return t;
}

StructuralSolution read_structural_solution(const std::string& dir_name, bool arrays, bool& found) {
  StructuralSolution s;
  const fs::path dir(dir_name);
  found = fs::exists(dir / "structure.json");
  if (!found) return s;
  nlohmann::json j;
  try {
    std::ifstream in(dir / "structure.json");
    j = nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    s.why = fmt::format("{}: unreadable ({})", (dir / "structure.json").string(), e.what());
    return s;
  }
  const auto num = [&](const char* k) { return j.contains(k) && j[k].is_number() ? j[k].get<double>() : NaN; };
  const auto count = [&](const char* k) { return j.contains(k) && j[k].is_number() ? j[k].get<std::size_t>() : std::size_t{0}; };
  s.solved = j.value("solved", false);
  s.why = j.value("why", std::string());
  s.frame = j.value("frame", 0);
  s.load_text = j.value("load", std::string());
  s.time = num("time");
  s.nodes = count("nodes"), s.elements = count("elements"), s.inverted = count("inverted");
  s.clamped_nodes = count("clamped_nodes"), s.symmetry_nodes = count("symmetry_nodes");
  s.loaded_nodes = count("loaded_nodes"), s.pressure_faces = count("pressure_faces");
  s.pressure_area = num("pressure_area");
  if (j.contains("force_applied") && j["force_applied"].is_array() && j["force_applied"].size() == 3)
    for (int d = 0; d < 3; ++d) s.force_applied[d] = j["force_applied"][d].get<double>();
  s.max_displacement = num("max_displacement");
  s.max_displacement_node = count("max_displacement_node");
  s.load_point_displacement = num("load_point_displacement");
  s.max_von_mises = num("max_von_mises");
  s.max_von_mises_element = count("max_von_mises_element");
  if (j.contains("layer_max_von_mises")) s.layer_max_von_mises = j["layer_max_von_mises"].get<std::vector<double>>();
  s.ccx = j.value("ccx", std::string());
  s.results_stamp = j.value("results_stamp", std::string());
  s.ccx_seconds = num("ccx_seconds");
  s.seconds = num("seconds");
  if (arrays && s.solved) {
    auto rd = vtkSmartPointer<vtkXMLUnstructuredGridReader>::New();
    rd->SetFileName((dir / "structure.vtu").string().c_str());
    rd->Update();
    vtkUnstructuredGrid* g = rd->GetOutput();
    vtkDataArray* u = g ? g->GetPointData()->GetArray("displacement") : nullptr;
    vtkDataArray* vm = g ? g->GetCellData()->GetArray("von_mises") : nullptr;
    if (!u || !vm || static_cast<std::size_t>(u->GetNumberOfTuples()) != s.nodes ||
        static_cast<std::size_t>(vm->GetNumberOfTuples()) != s.elements) {
      s.solved = false;
      s.why = fmt::format("{}: missing or not matching structure.json (rerun lamiflow structure)", (dir / "structure.vtu").string());
      return s;
    }
    s.displacement.resize(3 * s.nodes);
    for (std::size_t i = 0; i < s.nodes; ++i)
      for (int d = 0; d < 3; ++d) s.displacement[3 * i + d] = u->GetComponent(static_cast<vtkIdType>(i), d);
    s.von_mises.resize(s.elements);
    for (std::size_t e = 0; e < s.elements; ++e) s.von_mises[e] = vm->GetComponent(static_cast<vtkIdType>(e), 0);
  }
  return s;
}

std::string structural_results_stamp(const std::string& results) { return stamp_of(results); }

void record_structural_failure(const std::string& dir, const std::string& results, const std::string& why) {
  fs::create_directories(dir);
  StructuralSolution s;
  s.why = why;
  s.results_stamp = stamp_of(results);
  write_file_atomic((fs::path(dir) / "structure.json").string(), s.json());
}

}  // namespace lamiflow::reports
