#pragma once
/// \file results_file.hpp
/// results.h5: the contract scripts rely on (reports/README.md "Results file").
///
///   /mesh/nodes       (N x 3) reference coordinates, mm
///   /mesh/hexahedra   (M x 8) 0-based node ids, VTK/gmsh node order
///   /mesh/material    (M) material id, /mesh/layer (M) layer id
///   /history/<name>   1-D float64 arrays, one entry per history step
///   /frames/<k>       k zero-padded to 6 digits, attribute `time` (s):
///                     positions, velocities (N x 3), orientation (M x 6, order 11,22,33,12,13,23),
///                     stress (M x 6 Cauchy, MPa), pressure, jacobian, viscosity (M)
///   /failure          present only when the run stopped on an error: attributes
///                     message, step, element, time, kind ("instability" or "io"), and
///                     dataset position (3)
///   root `status`     "running" (written first), then "completed", "failed" or
///                     "interrupted"; `status_message` says why a run did not complete
///   /restart          the state a restart continues from (results_restart.cpp): two slots
///                     slot0, slot1 written in turn, attribute `complete` names the one last
///                     written whole (RestartMark)
/// The file is flushed after every frame so that a run that stops keeps its last good frame.
/// Every write is checked (IoError). Before each write the writer compares what it is about to
/// add with the room left (free disk space, the process's file size limit): when it would not
/// fit it stops with IoError before HDF5 writes anything, so the file stays consistent and
/// keeps room for the status and the /failure record (reports/README.md "Results file").
#include <cstdint>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "reports/file_io.hpp"

namespace lamiflow {
struct SimulationState;
}

namespace lamiflow::reports {

struct MeshView {
  std::span<const double> nodes;          ///< N*3, row-major
  std::span<const std::int64_t> hexahedra;///< M*8
  std::span<const std::int32_t> material; ///< M
  std::span<const std::int32_t> layer;    ///< M
  std::vector<std::string> material_names; ///< index = material id (attribute /mesh/material_names)
};

/// One frame; an empty span means "field not written in this frame".
struct FrameView {
  double time = 0.0;
  std::span<const double> positions;   ///< N*3
  std::span<const double> velocities;  ///< N*3
  std::span<const double> orientation; ///< M*6
  std::span<const double> stress;      ///< M*6
  std::span<const double> pressure;    ///< M
  std::span<const double> jacobian;    ///< M
  std::span<const double> viscosity;   ///< M
  /// Further per-node (3 components) or per-element (1 or 6 components) fields by name.
  std::map<std::string, std::pair<std::span<const double>, int>> extra; ///< name -> (data, components)
};

struct FailureInfo {
  std::string message;
  std::int64_t step = -1;
  std::int64_t element = -1;
  double time = 0.0;
  double position[3] = {0, 0, 0};
  std::string kind = "instability";  ///< "instability" (the solver's checks) or "io" (a failed write)
};

/// Run status values of the root attribute `status`.
inline constexpr const char* k_status_running = "running";
inline constexpr const char* k_status_completed = "completed";
inline constexpr const char* k_status_failed = "failed";
inline constexpr const char* k_status_interrupted = "interrupted";

/// The last complete restart state of a run (/restart attribute `complete`, int64[5] in this
/// order): its slot, and what the run had written when it was saved. A state is complete once
/// this mark names it: the mark is rewritten in place after the slot's data are flushed.
struct RestartMark {
  int slot = -1;                     ///< 0 or 1: /restart/slot0 or slot1
  std::int64_t frames = 0;           ///< frames written at the state (/frames/000000 .. frames - 1)
  std::int64_t history_samples = 0;  ///< history samples at the state
  std::int64_t step = 0;             ///< the step the run goes on with
  std::int64_t sequence = 0;         ///< restart states written so far, this one included
};

/// Writes results.h5. Creates (truncates) the file in the constructor.
class ResultsWriter {
 public:
  explicit ResultsWriter(const std::string& path);
  /// Opens an existing results.h5 to continue its run from the restart state `from`: removes
  /// the frames from from.frames on, the history samples past from.history_samples, /failure
  /// and the attributes of the run's end (status_message, steps, wall_seconds); the next frame
  /// written is from.frames. IoError when the file cannot be opened or lacks those frames.
  ResultsWriter(const std::string& path, const RestartMark& from);
  ~ResultsWriter();
  ResultsWriter(const ResultsWriter&) = delete;
  ResultsWriter& operator=(const ResultsWriter&) = delete;

  void write_mesh(const MeshView& mesh);
  /// Appends /frames/<k> with k = number of frames written so far; flushes the file.
  void write_frame(const FrameView& frame);
  /// (Re)writes every /history/<name> dataset from the full histories; flushes.
  void write_history(const std::map<std::string, std::vector<double>>& history);
  /// Root attributes (case title, version, resolved case text, ...).
  void write_attribute(const std::string& name, const std::string& value);
  void write_failure(const FailureInfo& failure);
  /// The root attribute `status` (a fixed-size string rewritten in place, so that it can be
  /// updated on a full disk) and, when not empty, `status_message`. Not subject to the room
  /// check (it uses the room the check keeps).
  void write_status(const std::string& status, const std::string& message = "");
  /// True once an HDF5 write itself failed (not the room check): the file may then be damaged
  /// and nothing more is written to it, not even at close.
  bool broken() const;
  /// /tools/<name>/vertices (V x 3, tool frame at t = 0, mm), /tools/<name>/triangles (T x 3,
  /// 0-based), attribute `moving` ("true"/"false"). The tool's rigid displacement of each frame
  /// is the frame's extra field `tool_offsets` (n_tools x 3, tools in /tools order of writing,
  /// attribute `order` on /tools).
  void write_tool(const std::string& name, std::span<const double> vertices, std::span<const std::int64_t> triangles,
                  bool moving);
  int frames_written() const;
  /// Writes a restart state into the slot not named by the current mark, flushes, then
  /// rewrites the mark (`at`'s frames, history_samples and step; slot and sequence are set
  /// here) and flushes again: a process killed anywhere in between leaves the previous state
  /// complete. Room-checked like every write.
  void write_restart(const SimulationState& state, const RestartMark& at);

 private:
  struct Impl;
  std::unique_ptr<Impl> m_impl;
};

/// Read access for tests, reports and scripts.
class ResultsReader {
 public:
  explicit ResultsReader(const std::string& path);
  ~ResultsReader();
  ResultsReader(const ResultsReader&) = delete;
  ResultsReader& operator=(const ResultsReader&) = delete;

  int frame_count() const;
  double frame_time(int k) const;
  bool has_frame_field(int k, const std::string& name) const;
  /// Returns the data flattened row-major; rows/cols give its shape (cols = 1 for 1-D).
  std::vector<double> frame_field(int k, const std::string& name, std::size_t* rows = nullptr,
                                  std::size_t* cols = nullptr) const;
  std::vector<std::string> history_names() const;
  std::vector<double> history(const std::string& name) const;
  std::vector<double> mesh_nodes() const;              ///< N*3
  std::vector<std::int64_t> mesh_hexahedra() const;    ///< M*8
  std::vector<std::int32_t> mesh_int(const std::string& name) const; ///< material / layer
  std::vector<std::string> material_names() const;  ///< attribute /mesh/material_names, by material id
  bool has_failure() const;
  FailureInfo failure() const;
  std::string attribute(const std::string& name) const; ///< root string attribute, "" if absent
  /// The run status: the root attribute `status`; for files written before it existed,
  /// "completed" or "failed" when the run's end was recorded (attribute `steps`), else "running".
  std::string status() const;
  std::vector<std::string> tool_names() const;          ///< in the order of `tool_offsets` rows
  std::vector<double> tool_vertices(const std::string& name) const;       ///< V*3
  std::vector<std::int64_t> tool_triangles(const std::string& name) const; ///< T*3
  bool tool_moving(const std::string& name) const;
  /// The mark of the last complete restart state; slot -1 when the file has none.
  RestartMark restart_mark() const;
  /// The restart state the mark names; IoError when its slot does not agree with the mark.
  SimulationState restart_state(const RestartMark& mark) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> m_impl;
};

}  // namespace lamiflow::reports
