#pragma once
/// \file vtk_export.hpp
/// results.pvd + one .vtu per frame (the charge) and one .vtp per frame and tool (VTK XML
/// writers, appended raw binary, LZ4-compressed), for ParaView. reports/README.md "Results, images and
/// the report" lists the arrays.
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "reports/metrics.hpp"

namespace lamiflow::reports {

/// A real array of write_mesh_vtu: `components` values per point (point = true) or per cell.
struct VtuRealArray {
  std::string name;
  int components = 1;
  bool point = false;
  std::vector<double> values;
};

/// One mesh as a VTK XML unstructured grid (.vtu, appended raw binary, LZ4) for ParaView:
/// points (N*3, mm), cells of `nodes_per_cell` ids each (8: VTK hexahedra, 3: triangles),
/// integer cell arrays (name, one value per cell) and real point or cell arrays. `lamiflow
/// geometry` writes the charge and the molds with it, `lamiflow structure` its solution.
void write_mesh_vtu(const std::string& path, std::span<const double> points, std::span<const std::int64_t> cells,
                    int nodes_per_cell, const std::vector<std::pair<std::string, std::vector<std::int32_t>>>& cell_arrays = {},
                    const std::vector<VtuRealArray>& real_arrays = {});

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
