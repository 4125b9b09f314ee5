// Trilinos and ML on threads: serial window solves run concurrently on OpenMP threads, and the
// parts of Trilinos and ML that are not thread-safe are serialised here.
#pragma once

#include <deal.II/lac/trilinos_precondition.h>

#include <mpi.h>

#include <memory>
#include <mutex>
#include <vector>

namespace periscale::homogenization::detail {

// Held by every ML set-up and every ML destruction (see WindowSolver::initialize_amg).
std::mutex& ml_mutex();
// Held while MPI_COMM_SELF is duplicated and while deal.II's default Trilinos objects are built.
std::mutex& comm_self_mutex();

// Building Trilinos objects calls collectives (an Epetra map's constructor calls
// MPI_Allreduce), and MPI forbids concurrent collectives on one communicator even under
// MPI_THREAD_MULTIPLE. So each serial window solve on a thread borrows a duplicate of
// MPI_COMM_SELF of its own: duplicates are made under comm_self_mutex() (MPI_Comm_dup is itself
// a collective), returned to the pool after the solve and reused; MPI_Finalize frees them.
// deal.II's default-constructed Trilinos objects share one global Epetra communicator on
// MPI_COMM_SELF, so those are built under the same lock, and only where needed. Guarded by
// BoundFieldsOnThreads.EqualOneThreadBitForBit and
// Homogenization.ThreadedAmgSetupIsSafeAndAgreesWithOneThreadWithinTolerance.
class SelfCommunicator {
public:
  SelfCommunicator();
  ~SelfCommunicator();
  SelfCommunicator(const SelfCommunicator&) = delete;
  SelfCommunicator& operator=(const SelfCommunicator&) = delete;
  MPI_Comm get() const { return comm_; }

private:
  MPI_Comm comm_ = MPI_COMM_SELF;
};

// A PreconditionAMG built under comm_self_mutex() (deal.II's default Trilinos objects live on
// MPI_COMM_SELF, see SelfCommunicator) whose ML hierarchy is destroyed under ml_mutex().
struct SerializedAMG {
  std::unique_ptr<dealii::TrilinosWrappers::PreconditionAMG> holder = [] {
    std::lock_guard<std::mutex> lock(comm_self_mutex());
    return std::make_unique<dealii::TrilinosWrappers::PreconditionAMG>();
  }();
  dealii::TrilinosWrappers::PreconditionAMG& amg = *holder;
  SerializedAMG() = default;
  SerializedAMG(const SerializedAMG&) = delete;
  SerializedAMG& operator=(const SerializedAMG&) = delete;
  ~SerializedAMG() {
    std::lock_guard<std::mutex> lock(ml_mutex());
    amg.clear();
  }
};

// Teuchos keeps a global stack of timers that Epetra's timed calls push and pop; solves on
// several threads interleave on it and Teuchos throws. Nothing here reads those timers.
void disable_trilinos_stacked_timer();

} // namespace periscale::homogenization::detail
