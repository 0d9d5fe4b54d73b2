#pragma once
/// \file run_case.hpp
/// Test support: run a scene from templates/scenes with --set overrides and keep every frame
/// in memory (no files).
#include <memory>
#include <string>
#include <vector>

#include "app/case_file.hpp"
#include "geometry/model_builder.hpp"
#include "core/case.hpp"
#include "core/simulation.hpp"

namespace lamiflow::test {

/// Node and element fields of one frame (SoA copies).
struct Frame {
  double time = 0.0;
  std::vector<double> x, y, z;
  std::vector<double> sig[6], A[6], p, jac, eta;
};

class FrameRecorder final : public OutputSink {
 public:
  void on_frame(const Simulation& s) override {
    Frame f;
    f.time = s.time();
    f.x.assign(s.x().begin(), s.x().end());
    f.y.assign(s.y().begin(), s.y().end());
    f.z.assign(s.z().begin(), s.z().end());
    for (int k = 0; k < 6; ++k) {
      f.sig[k].assign(s.stress(k).begin(), s.stress(k).end());
      f.A[k].assign(s.orientation(k).begin(), s.orientation(k).end());
    }
    f.p.assign(s.pressure().begin(), s.pressure().end());
    f.jac.assign(s.jacobian().begin(), s.jacobian().end());
    f.eta.assign(s.viscosity().begin(), s.viscosity().end());
    frames.push_back(std::move(f));
  }
  std::vector<Frame> frames;
};

inline std::string scene(const std::string& name) {
  return std::string(LAMIFLOW_SOURCE_DIR) + "/templates/scenes/" + name;
}

struct CaseRun {
  std::unique_ptr<Simulation> sim;
  FrameRecorder rec;
  RunSummary summary;
};

/// The model of templates/scenes/<name> with the overrides (progress output off).
inline ModelSpec scene_model(const std::string& name, std::vector<std::string> sets) {
  sets.push_back("output.progress_seconds=0");
  return geometry::make_model(app::read_case(scene(name), sets));
}

/// Runs a built model, keeping every frame in memory.
inline std::unique_ptr<CaseRun> run_model(const ModelSpec& model) {
  auto r = std::make_unique<CaseRun>();
  r->sim = std::make_unique<Simulation>(model);
  r->summary = r->sim->run(&r->rec);
  return r;
}

/// Reads templates/scenes/<name> with the overrides (progress output off) and runs it.
inline std::unique_ptr<CaseRun> run_scene(const std::string& name, std::vector<std::string> sets) {
  return run_model(scene_model(name, std::move(sets)));
}

/// Overrides of battery_carrier.toml for the small tray of the tests (500 x 400 x 40 mm,
/// quarter model, coarse meshes, square charge corners, lumped mass scaling, fillets in 12
/// facets per circle): suspension and
/// woven layers formed with contact in a few seconds.
inline const std::vector<std::string> SMALL_TRAY = {
    "mesh.charge.symmetry=\"quarter\"", "tray.length=500", "tray.width=400", "tray.depth=40", "tray.flange_width=80",
    "tray.corner_radius=30", "tray.bottom_fillet=10", "tray.flange_fillet=6", "tray.mesh_size=15",
    "charges[0].length=420", "charges[0].width=320", "charges[0].mesh_size=20", "layers[1].divisions=1",
    "charges[0].corner_chamfer=0",  // square corners (structured mesh): they form on this tray
    "press.schedule=[[41.0, 20.0], [7.0, 20.0], [5.0, 2.0], [3.0, 2.0]]", "output.frames=4",
    "time.selective_mass=\"off\"", "tray.curvature_segments=12",
    // The small tray is squeezed to 3 mm as before the scene held the LFT's volume: fixed kappa,
    // no press capacity, and the volume check of that time (the woven layer's St. Venant-
    // Kirchhoff compression gives way once the LFT no longer does: core/README.md).
    "materials.lft.kappa_mode=\"fixed\"", "press.capacity=0", "time.max_volume_change=0.75",
    // Fully Lagrangian, as its figures were measured before the scene remapped its LFT layers
    // (BatteryCarrierSmall.IncompressibleLftStallsThePressShortOfTheFinalGap runs the remap).
    "time.remap_interval=0",
    // The woven sheet as large as the LFT sheets (the scene cuts it one element short,
    // mesh.woven_edge_rings, which needs the remap).
    "mesh.woven_edge_rings=0"};  // as its figures in core/README.md were measured

/// Last value of a history series.
inline double last_value(const Simulation& s, const std::string& key) { return s.history().at(key).back(); }

}  // namespace lamiflow::test
