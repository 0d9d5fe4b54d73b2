#pragma once
/// \file results_sink.hpp
/// What a run leaves behind as it goes: results.h5 written through the run's output
/// callbacks, and summary.json at its end (reports/README.md "Results file").
#include <cstdint>
#include <string>
#include <vector>

#include "core/simulation.hpp"
#include "reports/results_file.hpp"

namespace lamiflow::reports {

/// Writes results.h5 as the run goes: the status "running" and the mesh at the start, frames
/// when due, the history with every frame and every 200 samples, the restart state at every
/// checkpoint (after each frame), /failure when the run stops
/// on an error, and the final status ("completed", "interrupted" or "failed"). It only
/// records: the run is driven by its caller. A failed write throws IoError out of the run.
class ResultsSink final : public OutputSink {
 public:
  /// `resolved`: the resolved case (TOML text), kept as the attribute resolved_case.
  ResultsSink(const std::string& path, std::string resolved);
  /// Continues the results.h5 of a run from its restart state `from` (ResultsWriter's
  /// continuing constructor): on_start then only writes the status "running" and the root
  /// attribute `restarts` (`restarts`: its value so far, this restart is added).
  ResultsSink(const std::string& path, std::string resolved, const RestartMark& from, std::string restarts);

  void on_start(const Simulation& s) override;
  void on_frame(const Simulation& s) override;
  void on_history(const Simulation& s) override;
  /// The history up to here, then the restart state (ResultsWriter::write_restart).
  void on_checkpoint(const Simulation& s) override;
  void on_failure(const Simulation& s, const SimulationError& e) override;
  void on_finish(const Simulation& s, const RunSummary& r) override;
  /// After an IoError out of the run: the status "failed" and a /failure record of kind "io"
  /// with `message`, where the file can still take them (best effort; never throws). Returns
  /// whether they were written.
  bool on_io_failure(const Simulation& s, const std::string& message) noexcept;
  /// An HDF5 write failed (ResultsWriter::broken): the file may be damaged.
  bool broken() const { return m_w.broken(); }

 private:
  ResultsWriter m_w;
  std::string m_resolved;
  RestartMark m_from;      ///< slot -1: a new run
  std::string m_restarts;  ///< the attribute `restarts`: where each restart went on from
  std::vector<double> m_pos, m_vel, m_ori, m_sig, m_cp, m_offsets;  ///< frame scratch, 3 or 6 per node/element
  long m_samples = 0;
};

/// Triangulation of tool k for the results file: mesh tools as given; planes and disks as a
/// square or a disk patch around the charge (1.5 times its plan extent), in the tool frame.
/// v: xyz per vertex (mm), t: three vertex ids per triangle.
void tool_triangulation(const Simulation& s, std::size_t k, std::vector<double>& v, std::vector<std::int64_t>& t);

/// summary.json of a finished run: the run's status ("completed" or "interrupted"), the run
/// summary's figures and the element kernels used (`kernel_isa`); non-finite optional figures
/// are written as null. Written atomically (write_file_atomic); throws IoError.
void write_summary_json(const std::string& path, const RunSummary& s, const std::string& kernel_isa,
                        double min_corner_jacobian_limit);

}  // namespace lamiflow::reports
