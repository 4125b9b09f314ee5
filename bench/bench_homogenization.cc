// Window-solve benchmark (issue targets): a random checkerboard window, all three boundary
// conditions, full apparent tensors. Prints one JSON line: seconds per BC, CG iterations, dofs,
// peak RSS. Usage: bench_homogenization [pixels_per_side=512] [pixels_per_grain=8]
//                  [physics=scalar|elasticity] [dim=2] [solver=automatic|direct|cg_amg] [bcs=dtm]
//                  [distributed]   (one window over all ranks of mpirun; else serial per rank)
// Environment: PERISCALE_AMG_TRANSLATIONS_ONLY=1 (no rotations in the AMG near-null space),
// PERISCALE_FLOATING_TRACTION=1 (elastic t without the pin, rigid modes projected).
#include "periscale/homogenization/apparent.h"

#include <mpi.h>
#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

using namespace periscale::homogenization;

int main(int argc, char** argv) {
  int provided = 0; // MULTIPLE: concurrent window solves call MPI inside deal.II/Trilinos
  MPI_Init_thread(&argc, &argv, MPI_THREAD_MULTIPLE, &provided);
  const std::size_t n = argc > 1 ? std::stoul(argv[1]) : 512;
  const std::size_t ppg = argc > 2 ? std::stoul(argv[2]) : 8;
  const Physics ph = argc > 3 ? physics_from_string(argv[3]) : Physics::scalar;
  const int dim = argc > 4 ? std::atoi(argv[4]) : 2;
  const std::string sol = argc > 5 ? argv[5] : "automatic";
  const std::string which = argc > 6 ? argv[6] : "dtm";
  // "distributed": one window over all MPI ranks (p4est + Trilinos); else serial on each rank
  const bool distributed = argc > 7 && std::string(argv[7]) == "distributed";
  int rank = 0, ranks = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  Phase a, b;
  a.conductivity = a.bulk_modulus = 1.;
  a.shear_modulus = 0.6;
  b.conductivity = b.bulk_modulus = 10.;
  b.shear_modulus = 6.;
  const auto m = random_checkerboard(dim, n / ppg, ppg, 0.5, a, b, 1);
  WindowOptions o;
  o.physics = ph;
  o.solver = sol == "direct"   ? LinearSolver::direct
             : sol == "cg_amg" ? LinearSolver::cg_amg
                               : LinearSolver::automatic;
  o.relative_tolerance = 1e-8;
  o.amg_rotations = std::getenv("PERISCALE_AMG_TRANSLATIONS_ONLY") == nullptr;
  o.floating_traction = std::getenv("PERISCALE_FLOATING_TRACTION") != nullptr;
  std::vector<BoundaryCondition> bcs;
  for (char c : which)
    bcs.push_back(c == 'd'   ? BoundaryCondition::d
                  : c == 't' ? BoundaryCondition::t
                             : BoundaryCondition::dt);
  const auto t0 = std::chrono::steady_clock::now();
  const auto r =
      distributed ? solve_window_distributed(m, o, bcs, MPI_COMM_WORLD) : solve_window(m, o, bcs);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  double rss_mb = double(ru.ru_maxrss) / 1024., rss_sum = rss_mb; // largest rank; all ranks
  MPI_Allreduce(MPI_IN_PLACE, &rss_mb, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
  MPI_Allreduce(MPI_IN_PLACE, &rss_sum, 1, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
  if (rank == 0 || !distributed) {
    std::printf("{\"pixels\": %zu, \"dim\": %d, \"physics\": \"%s\", \"dofs\": %zu, "
                "\"seconds_total\": %.3f",
                n, dim, to_string(ph).c_str(), r.dofs, s);
    for (const auto& t : r.tensors) {
      std::printf(", \"%s_seconds\": %.3f, \"%s_iterations\": [", to_string(t.bc).c_str(),
                  t.seconds, to_string(t.bc).c_str());
      for (std::size_t k = 0; k < t.iterations.size(); ++k)
        std::printf("%s%u", k ? ", " : "", t.iterations[k]);
      std::printf("], \"%s_C11\": %.6g", to_string(t.bc).c_str(), t.C[0]);
    }
    std::printf(", \"ranks\": %d, \"distributed\": %s, \"peak_rss_mb\": %.1f, "
                "\"peak_rss_sum_mb\": %.1f}\n",
                ranks, distributed ? "true" : "false", rss_mb, rss_sum);
  }
  MPI_Finalize();
  return 0;
}
