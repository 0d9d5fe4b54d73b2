#pragma once
/// \file structural_solve.hpp
/// The formed part under a structural load, solved by CalculiX (`lamiflow structure`,
/// reports/README.md "Structural load case"): the export's deck (structural_export.hpp) of
/// one frame, the load case of [structure.load] (clamped and symmetry node sets of the
/// frame's bounding box, a total force spread over a node set, a pressure on a skin of the
/// laminate) appended as one linear static step, ccx run on it, and its displacements and
/// stresses read back: written for ParaView (structure.vtu) and summarised for the report
/// (structure.json), which draws the displacement and von Mises maps.
#include <array>
#include <string>
#include <vector>

#include "reports/structural_export.hpp"

namespace lamiflow::reports {

/// [structure.load] of a case (core/case.hpp StructureSection): every set name is one of
/// xmin, xmax, ymin, ymax, zmin, zmax, the nodes within `tolerance` of that face of the
/// frame's bounding box.
struct StructuralLoad {
  std::vector<std::string> clamp;     ///< all three displacements held
  std::vector<std::string> symmetry;  ///< the displacement normal to the face held
  std::array<double, 3> force{0.0, 0.0, 0.0};  ///< N, in all, spread evenly over the nodes of force_on
  std::string force_on = "xmax";
  double pressure = 0.0;              ///< MPa on every face of the skin `pressure_on` (positive: onto the part)
  std::string pressure_on = "top";    ///< top | bottom skin of the laminate (reports/metrics.hpp boundary_skin)
  double tolerance = 0.2;             ///< mm
};

/// What one structural solve did; structure.json holds the same.
struct StructuralSolution {
  bool solved = false;              ///< ccx ran and its results were read
  std::string why;                  ///< when not solved: ccx's own error lines, or what failed
  int frame = 0;
  double time = 0.0;                ///< s, the frame's molding time
  std::size_t nodes = 0, elements = 0, inverted = 0;
  std::string load_text;            ///< the load case in words (sets, force, pressure)
  std::size_t clamped_nodes = 0, symmetry_nodes = 0, loaded_nodes = 0, pressure_faces = 0;
  double force_applied[3] = {0.0, 0.0, 0.0};  ///< N, the sum of the nodal loads
  double pressure_area = 0.0;       ///< mm^2 of the faces under pressure (frame geometry)
  double max_displacement = 0.0;    ///< mm, max |u| over the nodes
  std::size_t max_displacement_node = 0;      ///< 0-based
  /// mm, the mean over the loaded nodes of u along the force direction (the load point's
  /// compliance times the force); NaN without a force.
  double load_point_displacement = 0.0;
  double max_von_mises = 0.0;       ///< MPa, max over elements of the element's von Mises stress
  std::size_t max_von_mises_element = 0;      ///< 0-based
  std::vector<double> layer_max_von_mises;    ///< MPa, per molding layer
  double ccx_seconds = 0.0, seconds = 0.0;
  std::string ccx;                  ///< the program run
  std::string results_stamp;        ///< size and time of the results file solved (structural_results_stamp)
  std::vector<double> displacement; ///< N*3, mm (solved only)
  std::vector<double> von_mises;    ///< M, MPa: von Mises of the mean of the element's integration-point stresses
  std::string json() const;         ///< the summary as structure.json holds it (no per-node data)
  std::string text() const;         ///< a few lines for the terminal
};

/// The CalculiX program: $LAMIFLOW_CCX, else the ccx found when the build was configured,
/// else "ccx" on PATH.
std::string ccx_program();

/// Node ids (0-based) of `set` (xmin ... zmax) of the bounding box of x (N*3), within tol.
/// Throws std::invalid_argument naming `key` for a name outside the six.
std::vector<std::size_t> bbox_face_nodes(const std::vector<double>& x, const std::string& set, double tol, const std::string& key);

/// Abaqus face number (1..6, *DLOAD P1..P6 of C3D8) of the hexahedron face with the local
/// VTK nodes `face` (four of 0..7, as metrics.hpp HEX_FACES); 0 when it is no face.
int abaqus_hex_face(const int face[4]);

/// The numeric rows of the last block of a ccx .dat file whose header contains `what`
/// ("displacements", "stresses"): each row's numbers.
std::vector<std::vector<double>> ccx_dat_block(const std::string& dat, const std::string& what);
/// The same for several headers in one pass over the file (block b for whats[b]).
std::vector<std::vector<std::vector<double>>> ccx_dat_blocks(const std::string& dat, const std::vector<std::string>& whats);

/// Solves frame eo.frame (-1: the last) of the run `results` (RUN_DIR/results.h5) under `load`
/// in folder `dir` (created): model.inp (the export), part.inp (the step), part.dat, ccx.log,
/// structure.vtu (displacement, von_mises, layer) and structure.json. A deck that ccx refuses
/// (an inverted element, a singular system) gives solved = false with ccx's message, not an
/// exception. `load` has supports and a load (core/case.hpp check_structure_load, which the
/// case reader and `lamiflow structure` apply). Throws std::invalid_argument on bad input (a
/// set name, an empty set, a material without properties), IoError when a file cannot be written.
StructuralSolution solve_structure(const std::string& results, const std::string& dir, const StructuralExportOptions& eo,
                                   const StructuralLoad& load);

/// Records in DIR/structure.json a load case that could not be set up (solved = false, `why`),
/// so that the report says so instead of "no load case".
void record_structural_failure(const std::string& dir, const std::string& results, const std::string& why);

/// The results file's size and modification time, as solve_structure records them: the
/// report tells a solve of an earlier run by it.
std::string structural_results_stamp(const std::string& results);

/// The summary of a solve as structure.json holds it, with the arrays of structure.vtu when
/// `arrays` (the report's maps). `found` = false when DIR/structure.json is absent.
StructuralSolution read_structural_solution(const std::string& dir, bool arrays, bool& found);

}  // namespace lamiflow::reports
