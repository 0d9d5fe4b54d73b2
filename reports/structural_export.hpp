#pragma once
/// \file structural_export.hpp
/// The formed part as a structural model (`lamiflow export`, reports/README.md "Structural
/// export"): the mesh of one frame of results.h5, per element its material axes and
/// anisotropic stiffness, grouped into a bounded number of material cards, written as an
/// Abaqus/CalculiX input deck, an LS-DYNA keyword file or a VTK file with the full tensors.
///
/// Material axes per element:
/// - LFT (suspension materials): the principal axes of A (eigenvectors, eigenvalues
///   descending); the stiffness (core/materials/fibre_stiffness.hpp) in those axes depends on
///   the eigenvalues only, so the elements of one material are grouped by (lambda1, lambda2)
///   with k-means, one card per group evaluated at the group's mean eigenvalues.
/// - WFT (orthotropic materials): the warp a = F a0 and the weft b = F b0 carried by the
///   deformation gradient F at the centroid (reports/metrics.hpp wft_shear_angle), axis 1 = a,
///   axis 3 = a x b (the fabric's normal), axis 2 = axis 3 x axis 1; the in-plane shear angle
///   gamma = 90 deg - angle(a, b) is written per element. One card per woven material: the
///   orthotropic stiffness of [structure.wft] in those axes (the shear angle's effect on the
///   stiffness is not modelled).
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/materials/fibre_stiffness.hpp"
#include "core/materials/orthotropic.hpp"
#include "reports/metrics.hpp"

namespace lamiflow::reports {

/// Fibre and matrix and the closure of one LFT material.
struct LftMaterialSpec {
  stiffness::Constituents constituents;
  orientation::Closure closure = orientation::Closure::hybrid;
};

struct StructuralExportOptions {
  std::string format = "abaqus";              ///< abaqus | vtk | lsdyna
  int frame = -1;                             ///< frame index; -1: the last
  stiffness::Model model = stiffness::Model::mori_tanaka;
  long max_materials = 32;                    ///< cards per LFT material
  std::map<std::string, LftMaterialSpec> lft; ///< by material name (every suspension material of the run)
  OrthotropicParams wft;                      ///< woven layers (every orthotropic material of the run)
};

/// What the export did, also printed by the command.
struct StructuralExportSummary {
  int frame = 0;
  double time = 0.0;
  std::size_t nodes = 0, elements = 0, cards = 0;
  double max_rel_error = 0.0;   ///< grouping: max over LFT elements of |C_e - C_card|_F / |C_e|_F
  double rms_rel_error = 0.0;   ///< the same, root mean square
  double max_shear_angle = 0.0; ///< deg, max |gamma| over woven elements (0 without)
  std::size_t inverted = 0;     ///< elements with a corner scaled Jacobian <= 0 in the frame (a solver refuses them)
  double min_quality = 1.0;     ///< smallest corner scaled Jacobian of the frame
  std::string text() const;     ///< a few lines for the terminal
};

/// One frame of a run as the export and the map (structural_map.hpp) see it, per element
/// (solver order of results.h5).
struct FormedPart {
  int frame = 0;
  double time = 0.0;
  std::string title;                      ///< the case's title
  std::vector<double> x;                  ///< N*3 current positions
  std::vector<std::int64_t> hex;          ///< M*8, 0-based, VTK order (= Abaqus C3D8, LS-DYNA solid)
  std::vector<std::int32_t> layer, material;
  std::vector<std::string> layer_names;   ///< "L<i>_<material>"
  std::vector<std::string> material_names;///< by material id
  std::vector<std::string> material_types;///< by material id: suspension / orthotropic
  std::vector<double> axes;               ///< M*9: axis 1, axis 2, axis 3 (unit, right-handed), global frame
  std::vector<int> card;                  ///< M: card index
  std::vector<std::string> card_names;
  std::vector<stiffness::Matrix6> card_local;  ///< stiffness of each card in its element's axes
  std::vector<double> card_density;       ///< tonne/mm^3, the material's (metrics.hpp material_density)
  std::vector<double> shear_angle;        ///< M, deg, NaN outside woven layers
  std::vector<double> orientation;        ///< M*6 A (NaN for woven elements)
  std::vector<double> rel_error;          ///< M, grouping error (0 for woven)
  std::vector<double> E1;                 ///< M, E1 of the element's own stiffness in its axes (LFT: before grouping)
  double max_thickness = 0.0;             ///< mm, the largest column length of the frame (metrics.hpp column_thickness)
  double min_height = 0.0;                ///< mm, the smallest element height (bottom to top face centroid) of the frame
  bool woven(std::size_t e) const { return material_types[material[e]] == "orthotropic"; }
};

/// Reads frame o.frame (-1: the last) of RUN_DIR/results.h5 (or the results file given) with
/// its axes and cards. Throws std::invalid_argument on bad input as export_structure.
FormedPart read_formed_part(const std::string& run, const StructuralExportOptions& o);
/// The same from the open results file `r` (named `file` in messages) and its context, for a
/// caller that needs the context too (structural_solve.cpp: the skins of the laminate).
FormedPart read_formed_part(const ResultsReader& r, const RunContext& c, const std::string& file, const StructuralExportOptions& o);

/// Writes `p` as format (abaqus | lsdyna | vtk) to `output`; the summary of export_structure.
StructuralExportSummary write_formed_part(const FormedPart& p, const std::string& output, const std::string& format);

/// Abaqus node sets NXMIN ... NZMAX: the nodes on each face of the bounding box of x (N*3),
/// within 1e-6 of the extent; ids[i] is node i's id (empty: i + 1).
std::string abaqus_bbox_nsets(const std::vector<double>& x, const std::vector<std::int64_t>& ids = {});

/// Reads RUN_DIR/results.h5 (or the results file given), writes `output`. Throws
/// std::invalid_argument on bad input (an unknown format, a frame out of range, a material
/// without a spec: the message names the case keys), std::runtime_error on a write failure.
StructuralExportSummary export_structure(const std::string& run, const std::string& output,
                                         const StructuralExportOptions& o);

/// The LFT's local stiffness per element for the report's maps: E1 = the modulus along the
/// first principal direction of A (1/S11 of the stiffness in A's axes) and E1/E2; NaN outside
/// the suspension elements. Uses [structure] of the resolved case (c.info.structure: model,
/// closure, complete [structure.lft], the aspect ratio there or the LFT material's); returns
/// false and says why when they are not there (the report then has no stiffness maps).
bool local_stiffness_maps(const RunContext& c, const std::vector<double>& orientation, std::vector<double>& E1,
                          std::vector<double>& ratio, std::string& why);

/// The 21 constants of *ELASTIC, TYPE=ANISO (Abaqus and CalculiX) from a Voigt matrix (order
/// 11,22,33,12,13,23, engineering shears): D1111, D1122, D2222, D1133, D2233, D3333, D1112,
/// D2212, D3312, D1212, D1113, D2213, D3313, D1213, D1313, D1123, D2223, D3323, D1223, D1323,
/// D2323 (the upper triangle column by column), 8 per line.
std::string abaqus_aniso_lines(const stiffness::Matrix6& C);

/// The principal axes (axes: 9 values, rows axis 1, 2, 3) and eigenvalues (descending) of the
/// admissible projection of A (a: 6 components), the LFT's material axes of the export and the map.
void orientation_axes(const double* a, double* axes, double (&l)[3]);

/// `s` with every character but letters, digits and '_' replaced by '_' (Abaqus names).
std::string abaqus_safe_name(std::string s);

/// The LFT cards of one material, as the export and the map group them: the items' (lambda1,
/// lambda2) of A (pts: 2 per item) grouped by kmeans_2d into at most max_cards groups, one card
/// "<prefix>_<g>" per group at the group's mean (density `density`) appended to card_local,
/// card_names and card_density; per item its card index, the grouping error
/// |C_item - C_card|_F / |C_item|_F and (E1 non-null) E1 of its own stiffness.
void append_lft_cards(const std::vector<double>& pts, const LftMaterialSpec& spec, stiffness::Model model, long max_cards,
                      const std::string& prefix, double density, std::vector<stiffness::Matrix6>& card_local,
                      std::vector<std::string>& card_names, std::vector<double>& card_density, std::vector<int>& card,
                      std::vector<double>& rel_error, std::vector<double>* E1 = nullptr);

/// k-means of 2-D points (x0, y0, x1, y1, ...) into at most k groups (Lloyd's iteration from a
/// farthest-point start, deterministic). Returns the group of each point; `centres` gets the
/// group means (2 per group, only non-empty groups).
std::vector<int> kmeans_2d(const std::vector<double>& points, int k, std::vector<double>& centres);

}  // namespace lamiflow::reports
