// MPI for the whole process (mpi_session.h).
#include "periscale/workflows/mpi_session.h"

#include <mpi.h>

namespace periscale::workflows {

MpiSession::MpiSession(int& argc, char**& argv, Threads threads) {
  int provided = 0;
  MPI_Init_thread(&argc, &argv,
                  threads == Threads::multiple ? MPI_THREAD_MULTIPLE : MPI_THREAD_FUNNELED,
                  &provided);
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks_);
}

MpiSession::~MpiSession() {
  MPI_Finalize();
}

void MpiSession::barrier() const {
  MPI_Barrier(MPI_COMM_WORLD);
}

void MpiSession::abort(int code) const {
  MPI_Abort(MPI_COMM_WORLD, code);
  __builtin_unreachable();
}

} // namespace periscale::workflows
