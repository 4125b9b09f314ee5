// Benchmark of the paper's full impact problem (Fig. 8): 0.5 mm spacing, 128,000 granite +
// 16,000 steel nodes, horizon 3 spacings, 100 m/s, bonds intact, contact on.
//   bench_peridynamics [steps=20] [bond_model=elastic_brittle|microelastic|microplastic|lps]
//                      [spacing_m=0.5e-3] [skin_factor=0.3] [contact=1]
// Threads from OMP_NUM_THREADS. Last line: JSON with ms_per_step (mean over the steps, contact
// list rebuilds included) and its median,
// half_bond_updates_per_s, peak_rss_mb, nodes, half_bonds.
#include "periscale/peridynamics/system.h"

#include <omp.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

using namespace periscale::peridynamics;

int main(int argc, char** argv) {
  const int steps = argc > 1 ? std::atoi(argv[1]) : 20;
  const std::string model = argc > 2 ? argv[2] : "elastic_brittle";
  const double h = argc > 3 ? std::atof(argv[3]) : 0.5e-3;
  SolverOptions opt;
  opt.spacing = h;
  opt.bond_model = bond_model_from_string(model);
  if (argc > 4) opt.contact.skin_factor = std::atof(argv[4]);
  if (argc > 5) opt.contact.enabled = std::atoi(argv[5]) != 0;
  BodySpec steel{
      "impactor", Material::steel_4340(), {-0.005, 0., 0.}, {0.005, 0.02, 0.02}, {100., 0., 0.}};
  BodySpec granite{
      "column", Material::westerly_granite(), {0., 0., 0.}, {0.04, 0.02, 0.02}, {0., 0., 0.}};
  auto t0 = std::chrono::steady_clock::now();
  System s({steel, granite}, opt);
  s.finalize();
  const double setup = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::vector<double> ms;
  for (int n = 0; n < steps; ++n) {
    auto a = std::chrono::steady_clock::now();
    s.step();
    ms.push_back(1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count());
    if (std::getenv("PERISCALE_BENCH_VERBOSE"))
      std::fprintf(stderr, "step %d: %.2f ms, rebuilds so far %zu\n", n, ms.back(),
                   s.contact_rebuilds());
  }
  double mean = 0.;
  for (double m : ms) mean += m / ms.size(); // includes the steps that rebuilt the contact list
  std::sort(ms.begin(), ms.end());
  const double med = ms[ms.size() / 2];
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  const double hb = double(s.half_bonds());
  std::printf(
      "%s, %d threads: %zu nodes, %.0f half-bonds, setup %.2f s, dt %.3g s, mean %.2f "
      "ms/step, median %.2f (min %.2f, max %.2f), %zu contact rebuilds, %zu contact pairs\n",
      model.c_str(), omp_get_max_threads(), s.size(), hb, setup, s.dt(), mean, med, ms.front(),
      ms.back(), s.contact_rebuilds(), s.contact_pairs());
  std::printf("{\"bond_model\": \"%s\", \"threads\": %d, \"ms_per_step\": %.4g, "
              "\"ms_per_step_median\": %.4g, \"half_bond_updates_per_s\": %.4g, "
              "\"peak_rss_mb\": %.1f, \"nodes\": %zu, \"half_bonds\": %.0f, \"steps\": %d, "
              "\"contact_rebuilds\": %zu}\n",
              model.c_str(), omp_get_max_threads(), mean, med, hb / (mean * 1e-3),
              u.ru_maxrss / 1024., s.size(), hb, steps, s.contact_rebuilds());
}
