// Window-stage benchmark (issue 15, part 3): the pipeline's bound-field windows are many small
// windows of one shape. Solves the same `windows` random windows twice, side by side in one
// run: solve_window (mesh, DoFs, sparsity and constraints built per window) and WindowFamily
// (built once; small windows by a dense Cholesky of the reduced system), checks that the
// tensors agree (max |difference| / max |entry| per tensor, target 1e-12), and prints one JSON
// line with the milliseconds per window of both (median of `repeats` passes) and the speed-up.
// Usage: bench_window_family [pixels=4] [dim=3] [physics=elasticity] [windows=200] [repeats=5]
//                            [bcs=dt] [grains_per_side=2]
#include "periscale/homogenization/apparent.h"

#include <mpi.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

using namespace periscale::homogenization;

int main(int argc, char** argv) {
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_MULTIPLE, &provided);
  const std::size_t px = argc > 1 ? std::stoul(argv[1]) : 4;
  const int dim = argc > 2 ? std::atoi(argv[2]) : 3;
  const Physics ph = argc > 3 ? physics_from_string(argv[3]) : Physics::elasticity;
  const std::size_t windows = argc > 4 ? std::stoul(argv[4]) : 200;
  const int repeats = argc > 5 ? std::atoi(argv[5]) : 5;
  const std::string which = argc > 6 ? argv[6] : "dt";
  const std::size_t grains = argc > 7 ? std::stoul(argv[7]) : 2;
  std::vector<BoundaryCondition> bcs;
  for (char c : which)
    bcs.push_back(c == 'd'   ? BoundaryCondition::d
                  : c == 't' ? BoundaryCondition::t
                             : BoundaryCondition::dt);
  Phase a, b;
  a.conductivity = a.bulk_modulus = 1.;
  a.shear_modulus = 0.6;
  b.conductivity = b.bulk_modulus = 10.;
  b.shear_modulus = 6.;
  std::vector<Microstructure> ms;
  for (std::size_t w = 0; w < windows; ++w)
    ms.push_back(random_checkerboard(dim, grains, std::max<std::size_t>(1, px / grains), 0.5, a, b,
                                     100 + w));
  WindowOptions o;
  o.physics = ph;
  o.concurrent_bcs = false;
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  std::vector<double> t_old, t_new;
  double max_rel = 0.;
  std::size_t dofs = 0;
  for (int rep = 0; rep < repeats; ++rep) {
    std::vector<WindowResult> r_old, r_new;
    auto t0 = std::chrono::steady_clock::now();
    for (const auto& m : ms) r_old.push_back(solve_window(m, o, bcs));
    dofs = r_old.front().dofs;
    auto t1 = std::chrono::steady_clock::now();
    WindowFamily fam(ms.front(), o);
    for (const auto& m : ms) r_new.push_back(fam.solve(m, bcs));
    auto t2 = std::chrono::steady_clock::now();
    t_old.push_back(std::chrono::duration<double>(t1 - t0).count() / double(windows));
    t_new.push_back(std::chrono::duration<double>(t2 - t1).count() / double(windows));
    for (std::size_t w = 0; w < windows; ++w)
      for (std::size_t k = 0; k < bcs.size(); ++k)
        for (auto field : {&ApparentTensor::C, &ApparentTensor::S}) {
          const auto& a = r_old[w].tensors[k].*field;
          const auto& b = r_new[w].tensors[k].*field;
          double d = 0., ref = 0.;
          for (std::size_t e = 0; e < a.size(); ++e) {
            d = std::max(d, std::abs(a[e] - b[e]));
            ref = std::max(ref, std::abs(a[e]));
          }
          max_rel = std::max(max_rel, d / ref);
        }
  }
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  const double mo = median(t_old), mn = median(t_new);
  std::printf("{\"pixels\": %zu, \"dim\": %d, \"physics\": \"%s\", \"bcs\": \"%s\", \"windows\": "
              "%zu, \"repeats\": %d, \"dofs\": %zu, \"ms_per_window_solve_window\": %.4f, "
              "\"ms_per_window_family\": %.4f, \"speedup\": %.2f, \"max_rel_difference\": %.3g, "
              "\"peak_rss_mb\": %.1f}\n",
              px, dim, to_string(ph).c_str(), which.c_str(), windows, repeats, dofs, 1e3 * mo,
              1e3 * mn, mo / mn, max_rel, double(ru.ru_maxrss) / 1024.);
  MPI_Finalize();
  return max_rel <= 1e-12 ? 0 : 1;
}
