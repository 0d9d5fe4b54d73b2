#pragma once
/// \file vtk_export.hpp
/// results.pvd + one .vtu per frame (the charge) and one .vtp per frame and tool (VTK XML
/// writers, appended raw binary, LZ4-compressed), for ParaView. README "Results, images and
/// the report" lists the arrays.
#include <memory>
#include <string>

#include "reports/metrics.hpp"

namespace lamiflow::reports {

class VtkSeriesWriter {
 public:
  /// Files go to run_dir/vtk/, the collection to run_dir/results.pvd (written by finish()).
  VtkSeriesWriter(const RunContext& c, const std::string& run_dir);
  ~VtkSeriesWriter();
  VtkSeriesWriter(const VtkSeriesWriter&) = delete;
  VtkSeriesWriter& operator=(const VtkSeriesWriter&) = delete;

  /// Writes frame f; `fill` (may be null) adds the lower mold's `covered` cell array.
  void write_frame(const FrameData& f, const FrameMetrics& m, const FillResult* fill = nullptr);
  /// Writes results.pvd (timestep = frame time; part 0 the charge, part k+1 tool k).
  void finish();

 private:
  struct Impl;
  std::unique_ptr<Impl> m_impl;
};

}  // namespace lamiflow::reports
