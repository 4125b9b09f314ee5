// Window-solve benchmark (issue targets): a random checkerboard window, all three boundary
// conditions, full apparent tensors. Prints one JSON line: seconds per BC, CG iterations, dofs,
// peak RSS. Usage: bench_homogenization [pixels_per_side=512] [pixels_per_grain=8]
//                  [physics=scalar|elasticity] [dim=2] [solver=automatic|direct|cg_amg] [bcs=dtm]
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
  std::vector<BoundaryCondition> bcs;
  for (char c : which)
    bcs.push_back(c == 'd'   ? BoundaryCondition::d
                  : c == 't' ? BoundaryCondition::t
                             : BoundaryCondition::dt);
  const auto t0 = std::chrono::steady_clock::now();
  const auto r = solve_window(m, o, bcs);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  std::printf(
      "{\"pixels\": %zu, \"dim\": %d, \"physics\": \"%s\", \"dofs\": %zu, \"seconds_total\": %.3f",
      n, dim, to_string(ph).c_str(), r.dofs, s);
  for (const auto& t : r.tensors) {
    std::printf(", \"%s_seconds\": %.3f, \"%s_iterations\": [", to_string(t.bc).c_str(), t.seconds,
                to_string(t.bc).c_str());
    for (std::size_t k = 0; k < t.iterations.size(); ++k)
      std::printf("%s%u", k ? ", " : "", t.iterations[k]);
    std::printf("], \"%s_C11\": %.6g", to_string(t.bc).c_str(), t.C[0]);
  }
  std::printf(", \"peak_rss_mb\": %.1f}\n", ru.ru_maxrss / 1024.);
  MPI_Finalize();
  return 0;
}
