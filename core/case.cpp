#include "core/case.hpp"
#include "core/material_defaults.hpp"

#include <cctype>
#include <cmath>
#include <set>
#include <stdexcept>

#include <fmt/format.h>

#include "core/time/accuracy.hpp"

namespace lamiflow {

namespace {
constexpr double INF = std::numeric_limits<double>::infinity();
}

void CaseInfo::visit(Visitor& v) {
  v.begin_section("case", "Identification of the case.");
  v.value({"title", "-", "Title shown in outputs and reports."}, title);
  v.end_section();
}

void BlockMeshSection::visit(Visitor& v) {
  v.begin_section("block", "Structured block mesh (used when mesh.type = \"block\").");
  v.value({"origin", "mm", "Corner with the smallest coordinates [x, y, z].", -INF, INF, false, false, {}, 3, 3}, origin);
  v.value({"size", "mm", "Edge lengths [lx, ly, lz].", 0.0, INF, true, false, {}, 3, 3}, size);
  v.value({"divisions", "-", "Elements along x, y, z (the stacking axis is set by [[layers]] when given).", 1, 1e7, false, false, {}, 3, 3}, divisions);
  v.value({"stack_axis", "-", "Axis along which [[layers]] stack (thickness direction).", -INF, INF, false, false, {"x", "y", "z"}}, stack_axis);
  v.end_section();
}

void CylinderMeshSection::visit(Visitor& v) {
  v.begin_section("cylinder", "Disk mesh (O-grid) in the xy-plane, thickness along z from [[layers]] (mesh.type = \"cylinder\").");
  v.value({"radius", "mm", "Disk radius.", 0.0, INF, true}, radius);
  v.value({"core_divisions", "-", "Elements along each side of the square core (and around a quarter of the ring).", 1, 10000}, core_divisions);
  v.value({"ring_divisions", "-", "Elements radially in the outer ring.", 1, 10000}, ring_divisions);
  v.value({"quarter", "-", "Mesh one quarter (x >= 0, y >= 0) with node sets x0 and y0 for symmetry planes."}, quarter);
  v.end_section();
}

void ChargeMeshSection::visit(Visitor& v) {
  v.begin_section("charge", "Charges meshed with gmsh from [[charges]] and [[layers]] (mesh.type = \"charge\").");
  v.value({"symmetry", "-", "none, half (y >= 0, symmetry plane y = 0) or quarter (x >= 0, y >= 0); symmetry BCs are added.", -INF, INF, false, false, {"none", "half", "quarter"}}, symmetry);
  v.value({"z0", "mm", "Bottom of the laminate; < 0: on the tray's lower flange (depth - thickness), or 0 without a tray.", -1.0, INF}, z0);
  v.end_section();
}

void MeshSection::visit(Visitor& v) {
  v.begin_section("mesh", "Charge mesh. Node sets: block: xmin xmax ymin ymax zmin zmax all; cylinder: zmin zmax rim x0 y0 all; charge: bottom top x0 y0 all.");
  v.value({"type", "-", "Mesh generator: built-in block or cylinder, or gmsh charges.", -INF, INF, false, false, {"block", "cylinder", "charge"}}, type);
  v.value({"woven_edge_rings", "-", "Element rings of the woven (orthotropic) layers along the laminate's free edges (not symmetry planes) that are LFT instead, of the nearest suspension layer: the woven sheet is cut that much smaller than the LFT sheets, and the LFT fills the gap past its edge. With the column remap (time.remap_interval > 0) the LFT squeezed out from under the woven layer flows into them instead of tilting the edge's elements over (core/README.md \"Column remap of the LFT layers\"). 0: the layers end together.", 0, 1000}, woven_edge_rings);
  if (type == "block" || v.all_branches()) block.visit(v);
  if (type == "cylinder" || v.all_branches()) cylinder.visit(v);
  if (type == "charge" || v.all_branches()) charge.visit(v);
  v.end_section();
}

void TraySection::visit(Visitor& v) {
  v.begin_section("tray", "Parametric tray molds (seed Section 4, Fig. 8); defaults give the seed's 1736 x 1240 x 73 mm battery carrier.");
  v.value({"mold", "-", "tray: add the tools lower_mold (fixed) and upper_mold (press) from the keys below; none: no tray.", -INF, INF, false, false, {"none", "tray"}}, mold);
  v.value({"length", "mm", "Overall length (x), flange included.", 0.0, INF, true}, length);
  v.value({"width", "mm", "Overall width (y), flange included.", 0.0, INF, true}, width);
  v.value({"depth", "mm", "Overall height from the pocket bottom to the top of the flange.", 0.0, INF, true}, depth);
  v.value({"draft_angle", "deg", "Wall draft from the vertical.", 0.5, 45.0}, draft_angle);
  v.value({"corner_radius", "mm", "Plan-view corner radius of the pocket bottom (outer surface).", 0.0, INF, true}, corner_radius);
  v.value({"bottom_fillet", "mm", "Fillet between bottom and walls (outer surface; inner = minus thickness).", 0.0, INF, true}, bottom_fillet);
  v.value({"flange_width", "mm", "Width of the flange around the pocket.", 0.0, INF, true}, flange_width);
  v.value({"flange_fillet", "mm", "Fillet between wall and flange (outer surface; inner = plus thickness).", 0.0, INF}, flange_fillet);
  v.value({"thickness", "mm", "Part thickness: the final mold gap.", 0.0, INF, true}, thickness);
  v.value({"mesh_size", "mm", "Mold triangle size (refined on the fillets).", 0.0, INF, true}, mesh_size);
  v.value({"curvature_segments", "-", "Mold triangles per full circle on curved faces (fillets, plan corners): 24 keeps the chordal deviation of the 10 mm flange fillet at 0.09 mm, a tenth of a 1 mm layer (core/README.md \"Tray geometry and charges\").", 6, 120}, curvature_segments);
  v.end_section();
}

void ChargeSection::visit(Visitor& v) {
  v.value({"shape", "-", "rectangle or polygon.", -INF, INF, false, false, {"rectangle", "polygon"}}, shape);
  v.value({"length", "mm", "Rectangle length (x before rotation).", 0.0, INF, true}, length);
  v.value({"width", "mm", "Rectangle width (y before rotation).", 0.0, INF, true}, width);
  v.value({"center", "mm", "Rectangle centre [x, y].", -INF, INF, false, false, {}, 2, 2}, center);
  v.value({"rotation", "deg", "Rectangle rotation about z.", -360.0, 360.0}, rotation);
  v.value({"corner_chamfer", "mm", "Rectangle: each corner cut off by this length along both edges (0: square corners); a chamfered charge is meshed with unstructured quadrilaterals. Keeps the corners of a charge that overlaps the flange from folding over the pocket's plan corner (templates/README.md \"Full-scale battery carrier\").", 0.0, INF}, corner_chamfer);
  v.value({"points", "mm", "Polygon corners [[x, y], ...], counter-clockwise.", -INF, INF, false, false, {}, 0, 100000}, points);
  v.value({"mesh_size", "mm", "In-plane element size (seed: 5 mm).", 0.0, INF, true}, mesh_size);
}

void LayerSection::visit(Visitor& v) {
  v.value({"material", "-", "Name of a [materials.<name>] table.", -INF, INF, false, false, {}, 0, static_cast<std::size_t>(-1), true}, material);
  v.value({"thickness", "mm", "Layer thickness; the layers stack along the thickness axis from the bottom.", 0.0, INF, true}, thickness);
  v.value({"divisions", "-", "Elements through the layer thickness.", 1, 100000}, divisions);
  v.value({"angle", "deg", "In-plane angle of the orthotropic axis 1 from x (orthotropic layers; adds to the material's angle).", -360, 360}, angle);
  v.value({"A0", "-", "Initial orientation tensor [A11, A22, A33, A12, A13, A23] for a suspension layer (empty: the material's).", -1, 1, false, false, {}, 0, 6}, A0);
}

void MaterialSection::visit(Visitor& v) {
  v.value({"type", "-", "Constitutive model.", -INF, INF, false, false, {"suspension", "orthotropic"}}, type);
  const bool all = v.all_branches();
  if (type == "suspension" || all) {
    v.value({"eta_E", "MPa*s", "[suspension] Extensional viscosity along the fibres, Eq. (11) (Table 2: 4.7).", 0.0, INF, true}, eta_E);
    v.value({"eta_S", "MPa*s", "[suspension] Shear viscosity, Eq. (11) (Table 2: 0.094 = eta_E/50).", 0.0, INF, true}, eta_S);
    v.value({"kappa", "MPa", "[suspension] Penalty bulk modulus, Eq. (17) (Table 2: 88.7); initial value when adaptive.", 0.0, INF, true}, kappa);
    v.value({"kappa_mode", "-", "[suspension] fixed kappa; adaptive kappa from Eq. (19) (lagged one increment); limit: kappa raised per element where |J - 1| exceeds half of volume_tolerance (near-incompressibility held).", -INF, INF, false, false, {"fixed", "adaptive", "limit"}}, kappa_mode);
    v.value({"volume_tolerance", "-", "[suspension] kappa_mode = \"limit\": the largest |J - 1| the penalty is raised to prevent.", 0.0, 0.5, true}, volume_tolerance);
    v.value({"hourglass_model", "-", "[suspension] physical: co-rotated hourglass viscosity of a fully integrated element without parasitic shear (resists the thin layer's through-thickness modes); viscous: Flanagan-Belytschko eta sqrt(A_max).", -INF, INF, false, false, {"physical", "viscous"}}, hourglass_model);
    v.value({"viscosity", "-", "[suspension] iiso: informed isotropic viscosity, Eqs. (12)-(14); tensor: full anisotropic viscosity, Eq. (11).", -INF, INF, false, false, {"iiso", "tensor"}}, viscosity);
    v.value({"model", "-", "[suspension] Orientation evolution: Jeffery (Eq. 9), Folgar-Tucker (+ C_I), RSC, or the anisotropic rotary diffusion models iARD, pARD, MRD, ARD-RSC, iARD-RPR, pARD-RPR (core/README.md \"Fibre orientation\"; all but jeffery + quadratic + euler take the scalar per-element path).", -INF, INF, false, false, {"jeffery", "folgar-tucker", "rsc", "iard", "pard", "mrd", "ard-rsc", "iard-rpr", "pard-rpr"}}, model);
    v.value({"closure", "-", "[suspension] Fourth-order closure A4(A); exact: the exact closure of Jeffery's equation (Montgomery-Smith et al. 2011; 2-D closed form for planar A); siq: the symmetric implicit quadratic closure (Karl, Schneider, Boehlke 2023; no fitted coefficients).", -INF, INF, false, false, {"quadratic", "linear", "hybrid", "ibof", "orf", "exact", "siq"}}, closure);
    v.value({"scheme", "-", "[suspension] Orientation update per step: euler (seed A2.1), heun, rk4.", -INF, INF, false, false, {"euler", "heun", "rk4"}}, scheme);
    v.value({"xi", "-", "[suspension] Particle shape factor, Eq. (4); ignored when aspect_ratio > 0.", 0.0, 1.0, true, false}, xi);
    v.value({"aspect_ratio", "-", "[suspension] Fibre aspect ratio l/d; > 0 sets xi = (a^2-1)/(a^2+1), 0 uses xi.", 0.0, INF}, aspect_ratio);
    v.value({"C_I", "-", "[suspension] Folgar-Tucker interaction coefficient.", 0.0, 1.0}, C_I);
    v.value({"rsc_kappa", "-", "[suspension] RSC strain-reduction factor (1 = Folgar-Tucker); also ARD-RSC's kappa (Phelps & Tucker 2009 fitted 1/30).", 0.0, 1.0, true, false}, rsc_kappa);
    v.value({"iard_C_I", "-", "[suspension] iARD and iARD-RPR interaction coefficient (Tseng, Chang, Hsu 2016: 0.0562 for iARD; their iARD-RPR matching ARD-RSC used 0.025).", 0.0, 1.0}, iard_C_I);
    v.value({"iard_C_M", "-", "[suspension] iARD anisotropy factor C_M of C = C_I (I - C_M D.D/||D.D||) (Tseng et al. 2016: 0.9977; iARD-RPR: 1.0).", 0.0, 1.0}, iard_C_M);
    v.value({"pard_C_I", "-", "[suspension] pARD and pARD-RPR interaction coefficient (Tseng et al. 2018: 0.0169).", 0.0, 1.0}, pard_C_I);
    v.value({"pard_omega", "-", "[suspension] pARD weight Omega of C = C_I R diag(1, Omega, 1 - Omega) R^T (Tseng et al. 2018: 0.9868).", 0.5, 1.0}, pard_omega);
    v.value({"mrd_C_I", "-", "[suspension] MRD interaction coefficient (0.0198: Bakharev et al. 2018's fit, with their D2 = 0.4796, D3 = 0.0120; Moldflow computes it by default).", 0.0, 1.0}, mrd_C_I);
    v.value({"mrd_D", "-", "[suspension] MRD anisotropy [D1, D2, D3] of C = C_I R diag(D1, D2, D3) R^T (Moldflow's documented defaults 1.0, 0.8, 0.15).", 0.0, INF, false, false, {}, 3, 3}, mrd_D);
    v.value({"ard_b", "-", "[suspension] ARD-RSC [b1, b2, b3, b4, b5] of C = b1 I + b2 A + b3 A^2 + b4 D/gdot + b5 D^2/gdot^2 (Phelps & Tucker 2009, long-glass-fibre PP: 1.924e-4, 5.839e-3, 0.04, 1.168e-5, 0).", -INF, INF, false, false, {}, 5, 5}, ard_b);
    v.value({"rpr_alpha", "-", "[suspension] RPR retardance alpha of iARD-RPR and pARD-RPR (Tseng et al. 2016: 0.967; for pARD-RPR no published value was at hand, the same 0.967 is used).", 0.0, 1.0, false, true}, rpr_alpha);
    v.value({"rpr_beta", "-", "[suspension] RPR tuning factor beta of iARD-RPR (Tseng et al. 2016: 0).", 0.0, 1.0}, rpr_beta);
    v.value({"A0", "-", "[suspension] Initial orientation tensor [A11, A22, A33, A12, A13, A23] (Eq. 15: planar isotropic).", -1.0, 1.0, false, false, {}, 6, 6}, A0);
  }
  if (type == "orthotropic" || all) {
    v.value({"E1", "MPa", "[orthotropic] Warp modulus (Table 2: 4000).", 0.0, INF, true}, ortho.E1);
    v.value({"E2", "MPa", "[orthotropic] Weft modulus (Table 2: 4000).", 0.0, INF, true}, ortho.E2);
    v.value({"E3", "MPa", "[orthotropic] Through-thickness modulus (default E1/4, see core/README.md).", 0.0, INF, true}, ortho.E3);
    v.value({"nu12", "-", "[orthotropic] In-plane Poisson ratio (Table 2: 0.067); |nu12| < sqrt(E1/E2).", -INF, INF}, ortho.nu12);
    v.value({"nu13", "-", "[orthotropic] Poisson ratio 13 (default 0.3).", -INF, INF}, ortho.nu13);
    v.value({"nu23", "-", "[orthotropic] Poisson ratio 23 (default 0.3).", -INF, INF}, ortho.nu23);
    v.value({"G12", "MPa", "[orthotropic] In-plane shear modulus (Table 2: 300).", 0.0, INF, true}, ortho.G12);
    v.value({"G13", "MPa", "[orthotropic] Transverse shear modulus 13 (default G12).", 0.0, INF, true}, ortho.G13);
    v.value({"G23", "MPa", "[orthotropic] Transverse shear modulus 23 (default G12).", 0.0, INF, true}, ortho.G23);
    v.value({"angle", "deg", "[orthotropic] In-plane angle of axis 1 (warp) from x.", -360.0, 360.0}, ortho.angle_deg);
    v.value({"bending_ratio", "-", "[orthotropic] Bending and twisting stiffness relative to the elastic solid's with the in-plane moduli (E1 t^3/12); a fabric's is far lower (its fibres slide): B / (E1 t^3 / 12) from a cantilever test at the process temperature. Needs one element through the layer (layers[k].divisions = 1). 1: the seed's elastic solid.", 0.0, 1.0, true}, ortho.bending_ratio);
  }
  v.value({"density", "tonne/mm^3", "Density; default 1.455e-9 (suspension) or 1.73e-9 (orthotropic), Table 2. -1 selects the default.", -1.0, INF}, density);
  v.value({"hourglass", "-", "Hourglass coefficient; -1 selects the default: 1.0 (suspension physical, orthotropic), 0.1 (suspension viscous).", -1.0, 10.0}, hourglass);
}

double material_density(const MaterialSection& m) {
  if (m.density > 0) return m.density;
  return m.type == "suspension" ? 1.455e-9 : 1.73e-9;  // Table 2 of the seed paper
}

double material_hourglass(const MaterialSection& m) {
  if (m.hourglass >= 0) return m.hourglass;
  return m.type == "suspension" && m.hourglass_model != "physical" ? 0.1 : 1.0;
}

double material_xi(const MaterialSection& m) {
  return m.aspect_ratio > 0 ? orientation::xi_from_aspect_ratio(m.aspect_ratio) : m.xi;
}

void BcSection::visit(Visitor& v) {
  v.value({"type", "-", "fixed: zero velocity; velocity: prescribed velocity * history(t); symmetry: zero normal velocity (one component). Conditions on one node component must agree (else an error); a direction no condition, tool or friction holds is warned (core/README.md \"Boundary conditions\").", -INF, INF, false, false, {"fixed", "velocity", "symmetry"}}, type);
  v.value({"nodes", "-", "Node set name (see [mesh]).", -INF, INF, false, false, {}, 0, static_cast<std::size_t>(-1), true}, nodes);
  v.value({"components", "-", "Components the condition applies to: any of \"x\", \"y\", \"z\".", -INF, INF, false, false, {"x", "y", "z"}, 1, 3, true}, components);
  v.value({"velocity", "mm/s", "Prescribed velocity (type = velocity).", -INF, INF}, velocity);
  v.value({"history", "-", "Scale of the velocity over time as [[t (s), factor], ...], piecewise linear, constant beyond the ends; empty: 1.", -INF, INF, false, false, {}, 0, 100000}, history);
  v.value({"press", "-", "Record /history/press_force (N, positive in compression) and /history/gap for this set."}, press);
  v.value({"gap_to", "-", "Node set the gap is measured to along the prescribed component (press only)."}, gap_to);
}

void ToolSection::visit(Visitor& v) {
  v.value({"name", "-", "Tool name (history key tool_force_<name>).", -INF, INF, false, false, {}, 0, static_cast<std::size_t>(-1), true}, name);
  v.value({"shape", "-", "plane (infinite), disk (a platen of given radius) or mesh (triangulated surface from a file).", -INF, INF, false, false, {"plane", "disk", "mesh"}}, shape);
  v.value({"point", "mm", "A point of the plane, or the disk centre.", -INF, INF, false, false, {}, 3, 3}, point);
  v.value({"normal", "-", "Normal pointing from the tool towards the charge (its working side).", -INF, INF, false, false, {}, 3, 3}, normal);
  v.value({"radius", "mm", "Disk radius (shape = disk).", 0.0, INF}, radius);
  v.value({"file", "-", "Surface of a mesh tool, relative to the case file: STL (triangles counter-clockwise seen from the charge), or STEP/IGES (.step .stp .iges .igs, triangulated with gmsh and oriented towards `normal`)."}, file);
  v.value({"mesh_size", "mm", "Triangle size for a STEP/IGES tool (refined on curved faces); 0: a 50th of its bounding-box diagonal.", 0.0, INF}, mesh_size);
  v.value({"motion", "-", "fixed, or press: moves along press.direction with the press schedule.", -INF, INF, false, false, {"fixed", "press"}}, motion);
  v.value({"friction", "-", "Coulomb friction coefficient (0: frictionless, the seed's lubricated contact).", 0.0, 10.0}, friction);
}

void StructureSection::visit(Visitor& v) {
  v.begin_section("structure", "The formed part as a structural model (`lamiflow export`; core/README.md \"Structural stiffness\"); the molding run does not use it.");
  v.value({"model", "-", "Unit cell of the LFT: mori-tanaka (Tandon-Weng 1984) or halpin-tsai (Tucker-Liang 1999), orientation-averaged with A and the LFT material's closure (Advani-Tucker 1987).", -INF, INF, false, false, {"mori-tanaka", "halpin-tsai"}}, model);
  v.value({"closure", "-", "Closure giving A4 for the orientation average: ibof (exact at planar random A, measured), siq (exact there by construction), orf, hybrid, quadratic, linear, or material (the LFT material's own closure). quadratic and hybrid underestimate the in-plane modulus of planar random GF/PP by 54 % (core/README.md).", -INF, INF, false, false, {"ibof", "siq", "orf", "hybrid", "quadratic", "linear", "material"}}, closure);
  v.value({"max_materials", "-", "Material cards per LFT material: elements are grouped by the eigenvalues of A (k-means); the export reports the grouping error.", 1, 100000}, max_materials);
  v.begin_section("lft", "Fibre and matrix of the LFT (isotropic each). Required by the export when the part has an LFT layer; the seed gives only the fibre volume (20 % GF/PP); E-glass 72000 MPa, 0.22 and PP 1500 MPa, 0.35 are typical values (core/README.md).");
  v.value({"fibre_modulus", "MPa", "Young's modulus of the fibre (E-glass: 72000); 0: not given.", 0.0, INF}, fibre_modulus);
  v.value({"fibre_poisson", "-", "Poisson ratio of the fibre (E-glass: 0.22), -1 < nu < 0.5; -2: not given.", -2.0, 0.5, false, true}, fibre_poisson);
  v.value({"matrix_modulus", "MPa", "Young's modulus of the matrix at the structure's temperature (PP: 1500); 0: not given.", 0.0, INF}, matrix_modulus);
  v.value({"matrix_poisson", "-", "Poisson ratio of the matrix (PP: 0.35), -1 < nu < 0.5; -2: not given.", -2.0, 0.5, false, true}, matrix_poisson);
  v.value({"fibre_volume_fraction", "-", "Fibre volume fraction (seed Section 2.1: 0.20), 0 <= f < 1; -1: not given.", -1.0, 1.0, false, true}, fibre_volume_fraction);
  v.value({"aspect_ratio", "-", "Fibre length over diameter, >= 1; 0: the LFT material's aspect_ratio (which must then be > 0).", 0.0, INF}, aspect_ratio);
  v.end_section();
  v.begin_section("wft", "The woven layer at the structure's temperature, in its warp/weft axes after forming. In-plane defaults: seed Table 1 at 25 C; out-of-plane: this project's assumption (E3 = E1/4, nu13 = nu23 = 0.3, G13 = G23 = G12, as for the molding material).");
  v.value({"E1", "MPa", "Warp modulus (Table 1, 25 C: 20000).", 0.0, INF, true}, wft.E1);
  v.value({"E2", "MPa", "Weft modulus (Table 1, 25 C: 20000).", 0.0, INF, true}, wft.E2);
  v.value({"E3", "MPa", "Through-thickness modulus.", 0.0, INF, true}, wft.E3);
  v.value({"nu12", "-", "In-plane Poisson ratio (Table 1: 0.067).", -INF, INF}, wft.nu12);
  v.value({"nu13", "-", "Poisson ratio 13.", -INF, INF}, wft.nu13);
  v.value({"nu23", "-", "Poisson ratio 23.", -INF, INF}, wft.nu23);
  v.value({"G12", "MPa", "In-plane shear modulus (Table 1, 25 C: 3950).", 0.0, INF, true}, wft.G12);
  v.value({"G13", "MPa", "Transverse shear modulus 13.", 0.0, INF, true}, wft.G13);
  v.value({"G23", "MPa", "Transverse shear modulus 23.", 0.0, INF, true}, wft.G23);
  v.end_section();
  v.begin_section("load", "A linear static load case on the formed part, solved by CalculiX (`lamiflow structure`; `lamiflow run` solves it before the report, which shows its displacement and von Mises maps; reports/README.md \"Structural load case\"). Node sets are the faces of the formed part's bounding box: \"xmin\", \"xmax\", \"ymin\", \"ymax\", \"zmin\", \"zmax\" (the nodes within set_tolerance of that face). A quarter or half model needs its symmetry planes here.");
  static const std::vector<std::string> faces{"xmin", "xmax", "ymin", "ymax", "zmin", "zmax"};
  v.value({"clamp", "-", "Node sets held in all three directions; empty with no symmetry: no load case.", -INF, INF, false, false, faces, 0, 6}, clamp);
  v.value({"symmetry", "-", "Node sets held normal to their face only (symmetry planes of a half or quarter model: \"xmin\", \"ymin\").", -INF, INF, false, false, faces, 0, 6}, symmetry);
  v.value({"force", "N", "Total force [Fx, Fy, Fz], spread evenly over the nodes of force_on.", -INF, INF, false, false, {}, 3, 3}, force);
  v.value({"force_on", "-", "Node set carrying the force.", -INF, INF, false, false, faces}, force_on);
  v.value({"pressure", "MPa", "Pressure on every face of the skin pressure_on (positive: pushing onto the part), e.g. a battery's weight over the tray.", -INF, INF}, pressure);
  v.value({"pressure_on", "-", "Skin of the laminate carrying the pressure: top or bottom (as molded).", -INF, INF, false, false, {"top", "bottom"}}, pressure_on);
  v.value({"set_tolerance", "mm", "Distance from the bounding-box face within which a node belongs to its set.", 0.0, INF}, set_tolerance);
  v.end_section();
  v.end_section();
}

void PressSection::visit(Visitor& v) {
  v.begin_section("press", "The press moving the tools with motion = \"press\" (used only when there is one).");
  v.value({"direction", "-", "Closing direction of the moving tools.", -INF, INF, false, false, {}, 3, 3}, direction);
  v.value({"speed", "mm/s", "Closing speed when there is no schedule.", 0.0, INF, true}, speed);
  v.value({"schedule", "-", "Speed as a function of the gap: [[gap (mm), speed (mm/s)], ...], piecewise linear; empty: constant speed.", -INF, INF, false, false, {}, 0, 10000}, schedule);
  v.value({"initial_gap", "mm", "Gap at t = 0; 0: from the tools' points along the direction (plane and disk tools).", 0.0, INF}, initial_gap);
  v.value({"final_gap", "mm", "The press stops at this gap.", 0.0, INF}, final_gap);
  v.value({"dwell", "s", "Time held at the final gap before the run ends.", 0.0, INF}, dwell);
  v.value({"capacity", "N", "Maximum press force; the speed is reduced to hold it (0: unlimited).", 0.0, INF}, capacity);
  v.value({"ramp_time", "s", "The speed ramps up linearly from 0 over this time (no impulsive start).", 0.0, INF}, ramp_time);
  v.value({"stall_time", "s", "With a capacity: the press has stalled, and the run ends short of the final gap, once it has been held at its capacity below 1 % of the schedule's speed for this long.", 0.0, INF, true}, stall_time);
  v.end_section();
}

void TimeSection::visit(Visitor& v) {
  v.begin_section("time", "Time integration: central difference, stable step from the element wave and viscous limits (core/README.md \"Time step\").");
  v.value({"end_time", "s", "Simulated time; 0 with a [press]: until the press has closed and dwelt.", 0.0, INF}, end_time);
  v.value({"safety", "-", "Factor on the estimated stable step (> 1 only for stability studies).", 0.0, 100.0, true}, safety);
  v.value({"dt", "s", "Fixed time step; 0 = automatic.", 0.0, INF}, dt);
  v.value({"mass_scaling", "-", "off; fixed: scale element densities once so the step reaches target_dt; dynamic: also rescale every 100 steps.", -INF, INF, false, false, {"off", "fixed", "dynamic"}}, mass_scaling);
  v.value({"selective_mass", "-", "With mass scaling on: off (lumped: the added mass moves with the charge); columns: the mass a thin layer needs for target_dt goes only to the relative motion of the nodes of each through-thickness column, and the translational mass is what the in-plane element size needs (core/README.md \"Selective mass scaling\"). Tools with friction are not supported with columns.", -INF, INF, false, false, {"off", "columns"}}, selective_mass);
  v.value({"target_dt", "s", "Target stable step for mass scaling; 0 with mass scaling on: from time.accuracy.", 0.0, INF}, target_dt);
  v.value({"accuracy", "-", "Preset for what the case leaves open: with mass scaling on and target_dt = 0, the target that keeps the V10 inertia term of the squeeze below 5e-2 (draft), 1e-2 (standard) or 2e-3 (fine); core/README.md \"Accuracy presets\".", -INF, INF, false, false, {"draft", "standard", "fine"}}, accuracy);
  v.value({"orientation_interval", "-", "Steps between updates of the fibre orientation A of the suspension layers (Eq. 9): A advances over the time accumulated since its last update with the velocity gradient of that step, the viscosity uses the latest A in between; frame steps also update A. 1: every step (seed A2.1); core/README.md \"Run time against error\".", 1, 1e9}, orientation_interval);
  v.value({"remap_interval", "-", "Steps between column remaps of the LFT layers: their nodes go back onto the through-thickness columns of the woven layer and the suspension crosses the element faces instead (donor-cell advection of its volume, A and kappa), so that the layers can be squeezed out from under the WFT without their elements tilting over; columns on a free edge of a layer stay Lagrangian. 0: off (fully Lagrangian). core/README.md \"Column remap of the LFT layers\".", 0, 1e9}, remap_interval);
  v.value({"bulk_q1", "-", "Linear bulk viscosity coefficient.", 0.0, 10.0}, bulk_q1);
  v.value({"bulk_q2", "-", "Quadratic bulk viscosity coefficient.", 0.0, 100.0}, bulk_q2);
  v.value({"max_steps", "-", "Stop after this many steps.", 1, 1e12}, max_steps);
  v.value({"dt_floor", "-", "Stop with an error when the stable step falls below this fraction of the initial step.", 0.0, 1.0}, dt_floor);
  v.value({"energy_tolerance", "-", "Stop with an error when |energy balance error| exceeds this fraction of the work (instability).", 0.0, INF, true}, energy_tolerance);
  v.value({"max_volume_change", "-", "Stop with an error when an element's |J - 1| exceeds this.", 0.0, INF, true}, max_volume_change);
  v.value({"min_corner_jacobian", "-", "Element quality limit: elements whose corner scaled Jacobian falls below it are counted in the summary and the run ends with a warning.", -1.0, 1.0}, min_corner_jacobian);
  v.end_section();
}

void OutputSection::visit(Visitor& v) {
  v.begin_section("output", "What is written to results.h5 and when.");
  v.value({"frames", "-", "Frames at equal time intervals after the initial one.", 0, 100000}, frames);
  v.value({"history_every", "-", "Steps between history samples; 0 = automatic (about 1000 samples).", 0, 1e12}, history_every);
  v.value({"progress_seconds", "s", "Wall time between progress lines; 0 = silent.", 0.0, INF}, progress_seconds);
  v.value({"write_frames", "-", "Write frames (false: history only, for studies)."}, write_frames);
  v.end_section();
}

void Case::visit(Visitor& v) {
  info.visit(v);
  mesh.visit(v);
  {
    const std::size_t n = v.begin_array("layers", "Laminate stack from the bottom (block: along mesh.block.stack_axis; cylinder: along z).", layers.size());
    layers.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      v.begin_item(i);
      layers[i].visit(v);
      v.end_item();
    }
    v.end_array();
  }
  {
    std::vector<std::string> names;
    for (const auto& [k, m] : materials) names.push_back(k);
    names = v.begin_map("materials", "Materials by name, referenced by [[layers]].", names);
    std::map<std::string, MaterialSection> out;
    for (const auto& n : names) {
      MaterialSection m = materials.count(n) ? materials.at(n) : MaterialSection{};
      v.begin_entry(n);
      m.visit(v);
      v.end_entry();
      out.emplace(n, std::move(m));
    }
    materials = std::move(out);
    v.end_map();
  }
  {
    const std::size_t n = v.begin_array("bc", "Boundary conditions on node sets.", bcs.size());
    bcs.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      v.begin_item(i);
      bcs[i].visit(v);
      v.end_item();
    }
    v.end_array();
  }
  {
    const std::size_t n = v.begin_array("tools", "Rigid tools (molds, platens); frictionless hard contact with the charge's boundary nodes.", tools.size());
    tools.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      v.begin_item(i);
      tools[i].visit(v);
      v.end_item();
    }
    v.end_array();
  }
  tray.visit(v);
  {
    const std::size_t n = v.begin_array("charges", "Flat charges (mesh.type = \"charge\"), each with the [[layers]] stack.", charges.size());
    charges.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      v.begin_item(i);
      charges[i].visit(v);
      v.end_item();
    }
    v.end_array();
  }
  press.visit(v);
  time.visit(v);
  output.visit(v);
  structure.visit(v);
}

// ---------------------------------------------------------------------------------------------

void check_structure_load(const StructureSection& st) {
  if (!st.has_load()) return;
  if (st.clamp.empty() && st.symmetry.empty())
    throw std::invalid_argument("structure.load.clamp and structure.load.symmetry are both empty while structure.load has a load: "
                                "the structural load case needs supports (e.g. clamp = [\"xmin\"])");
  if (st.pressure == 0.0 && st.force[0] == 0.0 && st.force[1] == 0.0 && st.force[2] == 0.0)
    throw std::invalid_argument("structure.load.force = [0, 0, 0] and structure.load.pressure = 0 while structure.load has supports: "
                                "the structural load case has no load (e.g. force = [0, 0, -100] or pressure = 0.01)");
}

void give_woven_edge_to_suspension(ModelSpec& s, int rings) {
  const std::size_t nn = s.mesh.n_nodes();
  // Prescribed components as the simulation marks them (fixed and velocity conditions alike), so
  // that the edge given to the LFT is the free edge its flow front band and column remap see.
  std::vector<std::int32_t> dof(3 * nn, -1);
  for (const BoundaryCondition& bc : s.bcs) {
    const auto it = s.mesh.node_sets.find(bc.node_set);
    if (it == s.mesh.node_sets.end()) continue;
    for (const std::int32_t n : it->second)
      for (std::size_t d = 0; d < 3; ++d)
        if (bc.components[d]) dof[3 * static_cast<std::size_t>(n) + d] = 0;
  }
  const auto suspension = [&](std::size_t m) { return std::holds_alternative<SuspensionParams>(s.materials[m].law); };
  std::vector<int> nearest(s.materials.size(), -1);  // per layer: its nearest suspension layer
  for (std::size_t k = 0; k < s.materials.size(); ++k) {
    if (suspension(k)) continue;
    for (std::size_t d = 1; d < s.materials.size() && nearest[k] < 0; ++d) {
      if (k >= d && suspension(k - d)) nearest[k] = static_cast<int>(k - d);
      else if (k + d < s.materials.size() && suspension(k + d)) nearest[k] = static_cast<int>(k + d);
    }
  }
  bool woven = false, lft = false;
  for (std::size_t k = 0; k < s.materials.size(); ++k) (suspension(k) ? lft : woven) = true;
  if (!woven || !lft)
    throw std::invalid_argument(fmt::format("mesh.woven_edge_rings = {}: needs a woven (orthotropic) and a suspension layer in [[layers]]; this stack has {}",
                                            rings, woven ? "no suspension layer" : "no woven layer"));
  const std::vector<std::uint8_t> band = flow_front_band(s.mesh.hex, nn, dof, rings);
  for (std::size_t e = 0; e < s.mesh.n_elements(); ++e) {
    const auto k = static_cast<std::size_t>(s.mesh.layer[e]);
    if (!band[e] || suspension(k)) continue;
    s.mesh.layer[e] = nearest[k];
    s.element_material[e] = nearest[k];
  }
}

ModelSpec build_model(const Case& c) {
  if (c.mesh.type == "charge")
    throw std::invalid_argument("mesh.type = \"charge\" needs the geometry library: build the model with the lamiflow app");
  return build_model(c, Mesh{}, {});
}

ModelSpec build_model(const Case& c, Mesh external_mesh, std::vector<ToolSpec> extra_tools) {
  ModelSpec s;
  s.title = c.info.title;
  if (c.materials.empty()) throw std::invalid_argument("[materials]: at least one material is needed");
  // [structure.load] is solved after the run (`lamiflow structure`): an incomplete load case is
  // refused before a long run is spent on it.
  check_structure_load(c.structure);
  std::vector<LayerSection> layers = c.layers;
  if (layers.empty()) {
    if (c.materials.size() != 1)
      throw std::invalid_argument("[[layers]] is missing: with several materials, each layer must name its material");
    LayerSection l;
    l.material = c.materials.begin()->first;
    l.thickness = c.mesh.type == "block" ? c.mesh.block.size[c.mesh.block.stack_axis[0] - 'x'] : 1.0;
    l.divisions = c.mesh.type == "block" ? static_cast<long>(c.mesh.block.divisions[c.mesh.block.stack_axis[0] - 'x']) : 1;
    layers.push_back(l);
  }
  std::vector<LayerSpec> ls;
  for (std::size_t i = 0; i < layers.size(); ++i) {
    const auto& l = layers[i];
    if (!c.materials.count(l.material))
      throw std::invalid_argument(fmt::format("layers[{}].material = \"{}\" is not a [materials.<name>] table", i, l.material));
    ls.push_back({l.thickness, static_cast<int>(l.divisions)});
  }
  if (c.mesh.type == "charge") {
    s.mesh = std::move(external_mesh);
  } else if (c.mesh.type == "block") {
    const auto& b = c.mesh.block;
    const int axis = b.stack_axis[0] - 'x';
    double total = 0.0;
    for (const auto& l : ls) total += l.thickness;
    std::array<double, 3> size{b.size[0], b.size[1], b.size[2]};
    if (!c.layers.empty()) {
      if (std::abs(total - size[axis]) > 1e-9 * std::max(1.0, total))
        throw std::invalid_argument(fmt::format(
            "mesh.block.size[{}] = {} mm but the [[layers]] thicknesses add up to {} mm", axis, size[axis], total));
    }
    std::array<int, 3> div{};
    for (int d = 0; d < 3; ++d) {
      if (b.divisions[d] != std::floor(b.divisions[d]))
        throw std::invalid_argument(fmt::format("mesh.block.divisions[{}] = {} must be an integer", d, b.divisions[d]));
      div[d] = static_cast<int>(b.divisions[d]);
    }
    s.mesh = make_block({b.origin[0], b.origin[1], b.origin[2]}, size, div, axis, ls);
  } else {
    const auto& cy = c.mesh.cylinder;
    s.mesh = make_cylinder(cy.radius, static_cast<int>(cy.core_divisions), static_cast<int>(cy.ring_divisions), cy.quarter, ls);
  }
  // One material instance per layer (the layer's angle / A0 applied).
  for (std::size_t i = 0; i < layers.size(); ++i) {
    const auto& l = layers[i];
    const MaterialSection& m = c.materials.at(l.material);
    const std::string where = fmt::format("materials.{}", l.material);
    MaterialSpec spec;
    spec.name = l.material;
    if (m.type == "suspension") {
      SuspensionParams p;
      p.eta_E = m.eta_E;
      p.eta_S = m.eta_S;
      p.kappa = m.kappa;
      p.density = material_density(m);
      p.viscosity = m.viscosity == "tensor" ? ViscosityModel::tensor : ViscosityModel::iiso;
      p.kappa_mode = m.kappa_mode == "adaptive" ? KappaMode::adaptive
                     : m.kappa_mode == "limit"  ? KappaMode::limit
                                                : KappaMode::fixed;
      p.volume_tolerance = m.volume_tolerance;
      p.orientation.model = orientation::parse_model(m.model);
      p.orientation.closure = orientation::parse_closure(m.closure);
      p.scheme = orientation::parse_scheme(m.scheme);
      p.orientation.xi = material_xi(m);
      p.orientation.kappa_rsc = m.rsc_kappa;
      // One C_I per model family (each key with its published default).
      switch (p.orientation.model) {
        case orientation::Model::iard:
        case orientation::Model::iard_rpr:
          p.orientation.C_I = m.iard_C_I;
          break;
        case orientation::Model::pard:
        case orientation::Model::pard_rpr:
          p.orientation.C_I = m.pard_C_I;
          break;
        case orientation::Model::mrd:
          p.orientation.C_I = m.mrd_C_I;
          break;
        default:
          p.orientation.C_I = m.C_I;
      }
      p.orientation.C_M = m.iard_C_M;
      p.orientation.omega = m.pard_omega;
      p.orientation.mrd_D = {m.mrd_D[0], m.mrd_D[1], m.mrd_D[2]};
      p.orientation.ard_b = {m.ard_b[0], m.ard_b[1], m.ard_b[2], m.ard_b[3], m.ard_b[4]};
      p.orientation.rpr_alpha = m.rpr_alpha;
      p.orientation.rpr_beta = m.rpr_beta;
      const std::vector<double>& a = l.A0.empty() ? m.A0 : l.A0;
      if (a.size() != 6)
        throw std::invalid_argument(fmt::format("layers[{}].A0 must have 6 components [A11, A22, A33, A12, A13, A23]", i));
      p.A0 = {a[0], a[1], a[2], a[3], a[4], a[5]};
      p.hourglass_model = m.hourglass_model == "physical" ? HourglassModel::physical : HourglassModel::viscous;
      p.hourglass = material_hourglass(m);
      validate(p, l.A0.empty() ? where : fmt::format("layers[{}]", i));
      spec.law = p;
    } else {
      OrthotropicParams p = m.ortho;
      // bending_ratio scales the hourglass modes of the element: with n > 1 elements through the
      // layer, 1 - 1/n^2 of its bending is carried by the elements' membrane strains instead
      // (core/README.md "Hourglass control"), which it cannot reach.
      if (p.bending_ratio < 1.0 && l.divisions > 1)
        throw std::invalid_argument(fmt::format(
            "layers[{}].divisions = {} with {}.bending_ratio = {}: the bending ratio acts on a layer of one element through "
            "its thickness (with {} elements {:.0f} % of the bending is in their membrane strains, at the full modulus); set "
            "layers[{}].divisions = 1",
            i, l.divisions, where, p.bending_ratio, l.divisions, 100.0 * (1.0 - 1.0 / double(l.divisions * l.divisions)), i));
      p.density = material_density(m);
      p.angle_deg += l.angle;
      p.hourglass = material_hourglass(m);
      validate(p, where);
      spec.law = p;
    }
    s.materials.push_back(std::move(spec));
  }
  s.element_material.resize(s.mesh.n_elements());
  for (std::size_t e = 0; e < s.mesh.n_elements(); ++e) s.element_material[e] = s.mesh.layer[e];
  if (c.mesh.type == "charge" && c.mesh.charge.symmetry != "none") {
    // Symmetry planes of a half or quarter charge: zero normal velocity on x = 0 / y = 0.
    for (const char* set : {"x0", "y0"}) {
      if (!s.mesh.node_sets.count(set)) continue;
      BoundaryCondition bc;
      bc.node_set = set;
      bc.components[set[0] - 'x'] = true;
      s.bcs.push_back(bc);
    }
  }
  for (std::size_t i = 0; i < c.bcs.size(); ++i) {
    const BcSection& b = c.bcs[i];
    BoundaryCondition bc;
    bc.kind = b.type == "velocity" ? BcKind::velocity : BcKind::fixed;
    bc.node_set = b.nodes;
    for (const auto& comp : b.components) bc.components[comp[0] - 'x'] = true;
    if (b.type == "symmetry" && b.components.size() != 1)
      throw std::invalid_argument(fmt::format("bc[{}]: a symmetry plane fixes exactly one (the normal) component", i));
    bc.value = b.velocity;
    for (std::size_t r = 0; r < b.history.size(); ++r) {
      if (b.history[r].size() != 2)
        throw std::invalid_argument(fmt::format("bc[{}].history[{}] must be a pair [t, factor]", i, r));
      if (r > 0 && !(b.history[r][0] > b.history[r - 1][0]))
        throw std::invalid_argument(fmt::format("bc[{}].history: times must increase (row {})", i, r));
      bc.history.t.push_back(b.history[r][0]);
      bc.history.value.push_back(b.history[r][1]);
    }
    bc.press = b.press;
    bc.gap_to = b.gap_to;
    if (bc.press && (bc.kind != BcKind::velocity || b.components.size() != 1))
      throw std::invalid_argument(fmt::format("bc[{}]: press = true needs type = \"velocity\" and one component", i));
    s.bcs.push_back(bc);
  }
  bool press = false;
  for (ToolSpec& t : extra_tools) {
    press |= t.moving;
    s.tools.push_back(std::move(t));
  }
  for (std::size_t i = 0; i < c.tools.size(); ++i) {
    const ToolSection& t = c.tools[i];
    ToolSpec ts;
    ts.name = t.name;
    ts.shape = t.shape == "disk" ? ToolShape::disk : t.shape == "mesh" ? ToolShape::mesh : ToolShape::plane;
    ts.point = {t.point[0], t.point[1], t.point[2]};
    ts.normal = {t.normal[0], t.normal[1], t.normal[2]};
    ts.radius = t.radius;
    ts.moving = t.motion == "press";
    ts.friction = t.friction;
    press |= ts.moving;
    if (ts.shape == ToolShape::disk && !(t.radius > 0.0))
      throw std::invalid_argument(fmt::format("tools[{}] ('{}'): shape = \"disk\" needs radius > 0", i, t.name));
    if (ts.shape == ToolShape::mesh) {
      if (t.file.empty()) throw std::invalid_argument(fmt::format("tools[{}] ('{}'): shape = \"mesh\" needs a file", i, t.name));
      std::string ext = t.file.size() > 4 ? t.file.substr(t.file.find_last_of('.') + 1) : "";
      for (char& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
      if (ext == "step" || ext == "stp" || ext == "iges" || ext == "igs")
        throw std::invalid_argument(fmt::format("tools[{}] ('{}'): {} is a CAD file: it is triangulated by the lamiflow app (make_model), not by the core", i, t.name, t.file));
      ts.surface = read_stl(t.file);  // read_case made the path relative to the case file
    }
    s.tools.push_back(std::move(ts));
  }
  if (press) {
    PressSpec& p = s.press;
    p.enabled = true;
    p.direction = {c.press.direction[0], c.press.direction[1], c.press.direction[2]};
    p.speed = c.press.speed;
    for (std::size_t r = 0; r < c.press.schedule.size(); ++r) {
      if (c.press.schedule[r].size() != 2)
        throw std::invalid_argument(fmt::format("press.schedule[{}] must be a pair [gap (mm), speed (mm/s)]", r));
      p.schedule_gap.push_back(c.press.schedule[r][0]);
      p.schedule_speed.push_back(c.press.schedule[r][1]);
    }
    p.initial_gap = c.press.initial_gap;
    p.final_gap = c.press.final_gap;
    p.dwell = c.press.dwell;
    p.capacity = c.press.capacity;
    p.ramp_time = c.press.ramp_time;
    p.stall_time = c.press.stall_time;
    // A model cut by symmetry planes carries 1/2 per plane of the whole part's press force: the
    // press's capacity (a property of the press) is compared with the whole part's force. The
    // planes are counted as the report counts them: the axes of the symmetry conditions and the
    // charge's own planes (y = 0 for half, and x = 0 for quarter).
    std::set<int> planes;
    for (const BcSection& b : c.bcs)
      if (b.type == "symmetry" && !b.components.empty() && !b.components[0].empty()) planes.insert(b.components[0][0] - 'x');
    const std::string& sym = c.mesh.charge.symmetry;
    if (c.mesh.type == "charge" && (sym == "half" || sym == "quarter")) planes.insert(1);
    if (c.mesh.type == "charge" && sym == "quarter") planes.insert(0);
    p.force_scale = std::ldexp(1.0, static_cast<int>(planes.size()));
  }
  if (!(c.time.end_time > 0.0) && !press)
    throw std::invalid_argument("time.end_time = 0 is only allowed with a press (a tool with motion = \"press\"): give the simulated time in s");
  s.time = static_cast<const TimeControl&>(c.time);  // every number of [time]
  s.time.mass_scaling = c.time.mass_scaling == "fixed" ? MassScaling::fixed
                        : c.time.mass_scaling == "dynamic" ? MassScaling::dynamic : MassScaling::off;
  s.time.selective_mass = c.time.selective_mass == "columns";
  if (s.time.selective_mass && s.time.mass_scaling == MassScaling::off)
    throw std::invalid_argument("time.selective_mass = \"columns\" needs time.mass_scaling = \"fixed\" or \"dynamic\" (it decides where the scaled mass goes)");
  if (s.time.mass_scaling != MassScaling::off && !(s.time.target_dt > 0.0))
    s.time.target_dt = inertia_target_dt(s, accuracy_inertia_budget(c.time.accuracy)).target_dt;
  s.output.frames = static_cast<int>(c.output.frames);
  s.output.history_every = c.output.history_every;
  s.output.progress_seconds = c.output.progress_seconds;
  s.output.frames_enabled = c.output.write_frames;
  if (c.mesh.woven_edge_rings > 0) give_woven_edge_to_suspension(s, static_cast<int>(c.mesh.woven_edge_rings));
  check_bc_consistency(c, s);
  return s;
}

}  // namespace lamiflow
