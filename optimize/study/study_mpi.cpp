#include "optimize/study/study_mpi.hpp"

#include <cstdlib>

#ifdef LAMIFLOW_HAVE_MPI
#include <mpi.h>
#endif

namespace lamiflow::study {

bool started_by_mpirun() {
  return std::getenv("OMPI_COMM_WORLD_SIZE") != nullptr || std::getenv("PMI_SIZE") != nullptr ||
         std::getenv("PMIX_RANK") != nullptr;
}

#ifdef LAMIFLOW_HAVE_MPI
bool mpi_available() { return true; }
std::string mpi_note() { return "built with MPI (find_package(MPI) found it)"; }

MpiSession::MpiSession() {
  if (!started_by_mpirun()) return;
  int done = 0;
  MPI_Initialized(&done);
  if (!done) MPI_Init(nullptr, nullptr);
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  active = true;
}
MpiSession::~MpiSession() {
  if (active) MPI_Finalize();
}
void MpiSession::barrier() const {
  if (active) MPI_Barrier(MPI_COMM_WORLD);
}
bool MpiSession::any(bool value) const {
  if (!active) return value;
  int in = value ? 1 : 0, out = 0;
  MPI_Allreduce(&in, &out, 1, MPI_INT, MPI_LOR, MPI_COMM_WORLD);
  return out != 0;
}
#else
bool mpi_available() { return false; }
std::string mpi_note() {
  return "this lamiflow was built without MPI (CMake did not find it: install libopenmpi-dev and "
         "openmpi-bin, scripts/setup.sh does, and reconfigure)";
}
MpiSession::MpiSession() = default;
MpiSession::~MpiSession() = default;
void MpiSession::barrier() const {}
bool MpiSession::any(bool value) const { return value; }
#endif

}  // namespace lamiflow::study
