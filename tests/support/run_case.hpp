#pragma once
/// \file run_case.hpp
/// Test support: run a scene from templates/scenes with --set overrides and keep every frame
/// in memory (no files).
#include <memory>
#include <string>
#include <vector>

#include "app/case_file.hpp"
#include "app/model_builder.hpp"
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

/// Reads templates/scenes/<name> with the overrides (progress output off) and runs it.
inline std::unique_ptr<CaseRun> run_scene(const std::string& name, std::vector<std::string> sets) {
  sets.push_back("output.progress_seconds=0");
  auto r = std::make_unique<CaseRun>();
  r->sim = std::make_unique<Simulation>(app::make_model(app::read_case(scene(name), sets)));
  r->summary = r->sim->run(&r->rec);
  return r;
}

/// Last value of a history series.
inline double last_value(const Simulation& s, const std::string& key) { return s.history().at(key).back(); }

}  // namespace lamiflow::test
