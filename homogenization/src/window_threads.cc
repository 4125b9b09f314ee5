#include "window_threads.h"

#include <Teuchos_TimeMonitor.hpp>

namespace periscale::homogenization::detail {

std::mutex& ml_mutex() {
  static std::mutex m;
  return m;
}
std::mutex& comm_self_mutex() {
  static std::mutex m;
  return m;
}

namespace {
std::vector<MPI_Comm>& self_pool() {
  static std::vector<MPI_Comm> p;
  return p;
}
} // namespace

SelfCommunicator::SelfCommunicator() {
  int init = 0, fin = 0;
  MPI_Initialized(&init);
  MPI_Finalized(&fin);
  if (!init || fin) return; // no MPI: nothing to collide (Trilinos's serial stub)
  std::lock_guard<std::mutex> lock(comm_self_mutex());
  auto& free = self_pool();
  if (free.empty()) {
    MPI_Comm_dup(MPI_COMM_SELF, &comm_);
  } else {
    comm_ = free.back();
    free.pop_back();
  }
}
SelfCommunicator::~SelfCommunicator() {
  if (comm_ == MPI_COMM_SELF) return;
  std::lock_guard<std::mutex> lock(comm_self_mutex());
  self_pool().push_back(comm_);
}

void disable_trilinos_stacked_timer() {
  static std::once_flag once;
  std::call_once(once, [] { Teuchos::TimeMonitor::setStackedTimer(Teuchos::null); });
}

} // namespace periscale::homogenization::detail
