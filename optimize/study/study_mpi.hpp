#pragma once
/// \file study_mpi.hpp
/// MPI for `lamiflow doe` under mpirun (optional at build time: LAMIFLOW_HAVE_MPI). Each rank
/// runs the cases i with i % size == rank; rank 0 writes the summary after a barrier. Without
/// MPI support (or outside mpirun) there is one rank.
#include <string>

namespace lamiflow::study {

struct MpiSession {
  int rank = 0, size = 1;
  bool active = false;
  MpiSession();   ///< MPI_Init only when started by mpirun (OMPI_COMM_WORLD_SIZE or PMI_SIZE set)
  ~MpiSession();  ///< MPI_Finalize
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
  void barrier() const;
  /// Logical or over the ranks (e.g. "some case failed").
  bool any(bool value) const;
};

/// Whether this build has MPI support; the note says how it was built or why not.
bool mpi_available();
std::string mpi_note();
/// True when the process was started by mpirun/mpiexec (environment), MPI support or not.
bool started_by_mpirun();

}  // namespace lamiflow::study
