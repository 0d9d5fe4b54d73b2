#pragma once
/// \file case.hpp
/// Case-file sections as plain structs. Each struct declares its keys with default, unit,
/// admissible range and documentation in one place, its visit() function (STYLE.md 6); the
/// app's TOML reader, the resolved-case writer and `lamiflow help case` are visitors.
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "core/model.hpp"

namespace lamiflow {

/// Metadata of one case-file key.
struct Key {
  const char* name;
  const char* unit = "-";
  const char* doc = "";
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool min_open = false;                ///< min itself excluded
  bool max_open = false;                ///< max itself excluded
  std::vector<std::string> choices = {};///< admissible strings (empty: any)
  std::size_t min_len = 0, max_len = static_cast<std::size_t>(-1);  ///< array lengths
  bool required = false;
};

/// Walks the case structure; implemented by the reader, the writer and the help printer.
class Visitor {
 public:
  virtual ~Visitor() = default;
  virtual void value(const Key& k, double& v) = 0;
  virtual void value(const Key& k, long& v) = 0;
  virtual void value(const Key& k, bool& v) = 0;
  virtual void value(const Key& k, std::string& v) = 0;
  virtual void value(const Key& k, std::vector<double>& v) = 0;
  virtual void value(const Key& k, std::vector<std::string>& v) = 0;
  /// A list of rows such as [[t0, v0], [t1, v1]]; Key::min_len/max_len bound the row count.
  virtual void value(const Key& k, std::vector<std::vector<double>>& v) = 0;
  virtual void begin_section(const char* name, const char* doc) = 0;
  virtual void end_section() = 0;
  /// Array of tables [[name]]: returns the number of items to visit.
  virtual std::size_t begin_array(const char* name, const char* doc, std::size_t current) = 0;
  virtual void begin_item(std::size_t i) = 0;
  virtual void end_item() = 0;
  virtual void end_array() = 0;
  /// Table of named tables [name.<entry>]: returns the entry names to visit.
  virtual std::vector<std::string> begin_map(const char* name, const char* doc,
                                             const std::vector<std::string>& current) = 0;
  virtual void begin_entry(const std::string& entry) = 0;
  virtual void end_entry() = 0;
  virtual void end_map() = 0;
  /// True for the help printer: visit every alternative branch.
  virtual bool all_branches() const { return false; }
  /// Reports an inconsistency between keys (after they were read): names the key path.
  virtual void fail(const std::string& key, const std::string& message) = 0;
};

struct CaseInfo {
  std::string title = "lamiflow case";
  void visit(Visitor& v);
};

struct BlockMeshSection {
  std::vector<double> origin{0.0, 0.0, 0.0};
  std::vector<double> size{1.0, 1.0, 1.0};
  std::vector<double> divisions{1, 1, 1};
  std::string stack_axis = "z";
  void visit(Visitor& v);
};

struct CylinderMeshSection {
  double radius = 50.0;
  long core_divisions = 4;
  long ring_divisions = 4;
  bool quarter = true;
  void visit(Visitor& v);
};

struct ChargeMeshSection {
  std::string symmetry = "none";   ///< none | half (y >= 0) | quarter (x >= 0, y >= 0)
  double z0 = -1.0;                ///< bottom of the stack, mm; < 0: on the tray's lower flange (or 0)
  void visit(Visitor& v);
};

struct MeshSection {
  std::string type = "block";
  long woven_edge_rings = 0;  ///< element rings of the woven layers along the free edges given to the LFT
  BlockMeshSection block;
  CylinderMeshSection cylinder;
  ChargeMeshSection charge;
  void visit(Visitor& v);
};

/// Parametric tray molds (geometry/tray.hpp); `mold = "tray"` adds the tools lower_mold (fixed)
/// and upper_mold (press).
struct TraySection {
  std::string mold = "none";
  double length = 1736.0, width = 1240.0, depth = 73.0, draft_angle = 3.0, corner_radius = 60.0;
  double bottom_fillet = 15.0, flange_width = 200.0, flange_fillet = 10.0, thickness = 3.0, mesh_size = 20.0;
  long curvature_segments = 24;
  void visit(Visitor& v);
};

struct ChargeSection {
  std::string shape = "rectangle";
  double length = 1400.0, width = 900.0;
  std::vector<double> center{0.0, 0.0};
  double rotation = 0.0;
  double corner_chamfer = 0.0;
  std::vector<std::vector<double>> points;
  double mesh_size = 5.0;
  void visit(Visitor& v);
};

struct LayerSection {
  std::string material;
  double thickness = 1.0;
  long divisions = 1;
  double angle = 0.0;          ///< overrides the orthotropic material's angle
  std::vector<double> A0;      ///< overrides the suspension material's A0 (empty: keep)
  void visit(Visitor& v);
};

struct MaterialSection {
  std::string type = "suspension";
  // suspension
  double eta_E = 4.7, eta_S = 0.094, kappa = 88.7, density = -1.0;
  std::string viscosity = "iiso", kappa_mode = "fixed", hourglass_model = "physical";
  std::string model = "jeffery", closure = "quadratic", scheme = "euler";
  double xi = 1.0, aspect_ratio = 0.0, C_I = 0.0, rsc_kappa = 1.0;
  // Anisotropic rotary diffusion models: published defaults (core/README.md "Fibre orientation").
  double iard_C_I = 0.0562, iard_C_M = 0.9977, pard_C_I = 0.0169, pard_omega = 0.9868;
  double mrd_C_I = 0.0198, rpr_alpha = 0.967, rpr_beta = 0.0;
  std::vector<double> mrd_D{1.0, 0.8, 0.15};
  std::vector<double> ard_b{1.924e-4, 5.839e-3, 4.0e-2, 1.168e-5, 0.0};
  std::vector<double> A0{0.5, 0.5, 0.0, 0.0, 0.0, 0.0};
  double hourglass = -1.0;
  double volume_tolerance = 0.03;
  // orthotropic
  OrthotropicParams ortho;
  void visit(Visitor& v);
};

struct BcSection {
  std::string type = "fixed";
  std::string nodes;
  std::vector<std::string> components;
  double velocity = 0.0;
  std::vector<std::vector<double>> history;
  bool press = false;
  std::string gap_to;
  void visit(Visitor& v);
};

struct ToolSection {
  std::string name;
  std::string shape = "plane";
  std::vector<double> point{0.0, 0.0, 0.0};
  std::vector<double> normal{0.0, 0.0, 1.0};
  double radius = 0.0;
  std::string file;
  double mesh_size = 0.0;
  std::string motion = "fixed";
  double friction = 0.0;
  void visit(Visitor& v);
};

struct PressSection {
  std::vector<double> direction{0.0, 0.0, -1.0};
  double speed = 1.0;
  std::vector<std::vector<double>> schedule;
  double initial_gap = 0.0, final_gap = 0.0, dwell = 0.0, capacity = 0.0, ramp_time = 0.0, stall_time = 0.05;
  void visit(Visitor& v);
};

/// [time]: the solver's TimeControl itself (its numbers and their defaults, stated once in
/// core/model.hpp), with the keys that are words in a case file. The words hide the base's
/// enum and flag of the same name; build_model sets those from them.
struct TimeSection : TimeControl {
  std::string mass_scaling = "off";    ///< off | fixed | dynamic (TimeControl::mass_scaling)
  std::string selective_mass = "off";  ///< off | columns (TimeControl::selective_mass)
  std::string accuracy = "standard";   ///< draft | standard | fine (core/time/accuracy.hpp)
  void visit(Visitor& v);
};

struct OutputSection {
  long frames = 10;
  long history_every = 0;
  double progress_seconds = 2.0;
  bool write_frames = true;
  void visit(Visitor& v);
};

/// [structure]: what `lamiflow export` needs to turn the formed part into a structural model
/// (core/README.md "Structural stiffness"). Not used by the molding run.
struct StructureSection {
  std::string model = "mori-tanaka";   ///< LFT unit cell: mori-tanaka | halpin-tsai
  std::string closure = "ibof";        ///< A4 of the average: a closure name, or "material" (the LFT's own)
  long max_materials = 32;             ///< material cards per LFT material (clusters of A's eigenvalues)
  // [structure.lft]: fibre and matrix, 0 = not given (export then names the keys)
  double fibre_modulus = 0.0, fibre_poisson = -2.0, matrix_modulus = 0.0, matrix_poisson = -2.0;
  double fibre_volume_fraction = -1.0;
  double aspect_ratio = 0.0;           ///< 0: the LFT material's aspect_ratio
  // [structure.wft]: the woven layer at the structure's temperature (seed Table 1, 25 C)
  OrthotropicParams wft{20000.0, 20000.0, 5000.0, 0.067, 0.3, 0.3, 3950.0, 3950.0, 3950.0};
  // [structure.load]: a load case on the formed part (`lamiflow structure`, CalculiX); sets are
  // faces of the formed part's bounding box: xmin, xmax, ymin, ymax, zmin, zmax
  std::vector<std::string> clamp, symmetry;
  std::vector<double> force{0.0, 0.0, 0.0};  ///< N, in all, over the nodes of force_on
  std::string force_on = "xmax";
  double pressure = 0.0;                     ///< MPa on the skin pressure_on
  std::string pressure_on = "top";
  double set_tolerance = 0.2;                ///< mm
  bool has_load() const { return !clamp.empty() || !symmetry.empty() || pressure != 0.0 || force[0] != 0.0 || force[1] != 0.0 || force[2] != 0.0; }
  void visit(Visitor& v);
};

/// A whole case file.
struct Case {
  CaseInfo info;
  MeshSection mesh;
  std::vector<LayerSection> layers;
  std::map<std::string, MaterialSection> materials;
  std::vector<BcSection> bcs;
  std::vector<ToolSection> tools;
  TraySection tray;
  std::vector<ChargeSection> charges;
  PressSection press;
  TimeSection time;
  OutputSection output;
  StructureSection structure;
  std::string base_dir;  ///< folder of the case file (tool files are relative to it); not a key
  std::string file;      ///< the case file as given (messages); not a key
  void visit(Visitor& v);
};

/// [structure.load] with a load has supports and a load, else std::invalid_argument naming the
/// keys. build_model applies it (a case is refused before its run), `lamiflow structure` on the
/// case with its --set.
void check_structure_load(const StructureSection& st);

/// Builds the model (mesh, materials per element, BCs, controls). Throws std::invalid_argument
/// naming the case key on inconsistent input. `mesh` and `extra_tools` come from the geometry
/// library for mesh.type = "charge" (the app's make_model); core builds the built-in meshes.
/// mesh.woven_edge_rings: the elements of the woven (non-suspension) layers within `rings`
/// element rings of the laminate's free lateral edges (flow_front_band in core/mesh/mesh.hpp:
/// faces whose nodes share a component that s.bcs prescribe, such as symmetry planes, excluded) take the layer and
/// material of the nearest suspension layer of the stack (the one below on a tie). Throws
/// std::invalid_argument naming the key when the stack lacks a woven or a suspension layer.
void give_woven_edge_to_suspension(ModelSpec& s, int rings);

ModelSpec build_model(const Case& c);
ModelSpec build_model(const Case& c, Mesh mesh, std::vector<ToolSpec> extra_tools);

/// Contradicting boundary conditions (core/bc_check.cpp): two conditions of `s` (the model of
/// `c`) that prescribe different velocities to one component of one node (fixed and symmetry
/// hold it at zero; a velocity condition prescribes velocity * history(t)) throw
/// std::invalid_argument naming the case file, both entries (bc[i] and their keys), the node
/// and its position. Conditions that agree (two zero ones, or equal velocities) are admitted.
/// build_model calls it.
void check_bc_consistency(const Case& c, const ModelSpec& s);

/// Directions in which nothing holds the model (core/bc_check.cpp): no boundary condition acts
/// on that component of any node, no tool surface faces that direction and no tool has
/// friction, so the charge can move as a rigid body along it. One warning per direction.
std::vector<std::string> bc_support_warnings(const Case& c, const ModelSpec& s);

/// Layers with one element through their thickness in a model with a curved mold (a mesh tool
/// whose facets turn by more than 10 degrees), each with the effect measured on the reduced
/// carrier (core/resolution_check.cpp). One warning per layer.
std::vector<std::string> resolution_warnings(const Case& c, const ModelSpec& s);

}  // namespace lamiflow
