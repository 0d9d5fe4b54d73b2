#pragma once
/// \file file_io.hpp
/// Output that fails loudly: the error type of every failed write of a run's files (the app
/// turns it into exit code 4) and the atomic text-file writer used for summary.json and
/// resolved.toml.
#include <stdexcept>
#include <string>
#include <string_view>

namespace lamiflow::reports {

/// A write that did not happen: a full disk, a file size limit, a directory or a read-only
/// file in the way. The message names the file and the cause.
class IoError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Writes `text` to `path` atomically: into `path.tmp` beside it, flushed to the disk
/// (fsync), then renamed over `path`, so that readers see the old file or the whole new one.
/// Every step is checked; on failure the temporary file is removed and IoError names the file
/// and the system's reason.
void write_file_atomic(const std::string& path, std::string_view text);

/// The files a run leaves in its folder: resolved.toml, results.h5, summary.json,
/// results.pvd and the folders report/ and vtk/ (reports/README.md).
/// True when `dir` holds any of them (another run's output).
bool holds_run(const std::string& dir);
/// Removes the files and folders of a run from `dir` (those above and their temporary
/// files), nothing else; throws IoError when one cannot be removed.
void clear_run(const std::string& dir);

/// Fault injection for the tests of crash safety (reports/README.md "Restart"): with the
/// environment variable LAMIFLOW_FAULT_KILL=NAME:N, the N-th call of fault_point(NAME) in the
/// process (counted from 1) kills the process with SIGKILL (NAME:N:INT, NAME:N:TERM: sends it
/// SIGINT or SIGTERM instead, which the run handles as ever). The points: `history` (every
/// history sample of a run), `frame` (a frame's data written, not yet flushed), `history_write`
/// (the history written, not yet flushed) and `restart` (a restart slot written, its mark not
/// yet). Without the variable a call only reads a flag.
void fault_point(const char* name);

}  // namespace lamiflow::reports
