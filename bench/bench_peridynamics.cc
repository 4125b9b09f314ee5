// Benchmark of the paper's full impact problem (Fig. 8): 0.5 mm spacing, 128,000 granite +
// 16,000 steel nodes, horizon 3 spacings, 100 m/s, bonds intact, contact on.
//   bench_peridynamics [steps=20] [bond_model=elastic_brittle|microelastic|microplastic|lps]
//                      [spacing_m=0.5e-3] [skin_factor=0.3] [contact=1]
//                      [influence_function=one|inverse_distance]   (lps only; LAMMPS peri/lps
//                      uses omega = 1/|xi|, i.e. inverse_distance)
// Threads from OMP_NUM_THREADS; under `mpirun -np P` the one run is spread over P ranks (domain
// decomposition, System::distribute). Last line (rank 0): JSON with ms_per_step (mean over the
// steps, contact list rebuilds included) and its median, half_bond_updates_per_s, peak_rss_mb
// (rank 0) and its maximum over ranks, nodes, half_bonds, ranks, and the state hash after the
// steps (equal for every P: bit-identity); with PERISCALE_BENCH_CHECKPOINT=path also
// checkpoint_write_s and synchronize_s (-1 without; the time of gathered_kinematics(), every
// node's positions and velocities on every rank, under the key's old name).
// PERISCALE_BENCH_JOINT=1: a closed joint (bond_cut) through the column's middle, normal (1, 0.5,
// 0), as a jointed study case sets up (the set-up then changes bonds; joint_half_bonds in the
// JSON). setup_s: constructor to the end of finalize; setup_peak_rss_mb_max_over_ranks: the peak
// RSS then (where it equals peak_rss_mb_max_over_ranks, the set-up is the peak).
#include "periscale/peridynamics/bond_models.h"
#include "periscale/peridynamics/system.h"

#include <mpi.h>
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
  int provided = 0, rank = 0, ranks = 1;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  const int steps = argc > 1 ? std::atoi(argv[1]) : 20;
  const std::string model = argc > 2 ? argv[2] : "elastic_brittle";
  const double h = argc > 3 ? std::atof(argv[3]) : 0.5e-3;
  SolverOptions opt;
  opt.spacing = h;
  opt.bond_model = bond_model_from_string(model);
  if (argc > 4) opt.contact.skin_factor = std::atof(argv[4]);
  if (argc > 5) opt.contact.enabled = std::atoi(argv[5]) != 0;
  if (argc > 6) opt.influence_function = influence_function_from_string(argv[6]);
  BodySpec steel{
      "impactor", Material::steel_4340(), {-0.005, 0., 0.}, {0.005, 0.02, 0.02}, {100., 0., 0.}};
  BodySpec granite{
      "column", Material::westerly_granite(), {0., 0., 0.}, {0.04, 0.02, 0.02}, {0., 0., 0.}};
  auto t0 = std::chrono::steady_clock::now();
  System s({steel, granite}, opt);
  std::size_t joint_half_bonds = 0;
  if (const char* j = std::getenv("PERISCALE_BENCH_JOINT"); j && std::string(j) == "1")
    joint_half_bonds =
        s.break_bonds_through_slab({0.02, 0.01, 0.01}, {1., 0.5, 0.}, 0., 1, bond_cut);
  if (ranks > 1) s.distribute(MPI_COMM_WORLD);
  s.finalize();
  const double setup = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  double setup_rss = 0.;
  {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    const double mine = u.ru_maxrss / 1024.;
    MPI_Allreduce(&mine, &setup_rss, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
  }
  std::vector<double> ms;
  for (int n = 0; n < steps; ++n) {
    MPI_Barrier(MPI_COMM_WORLD);
    auto a = std::chrono::steady_clock::now();
    s.step();
    ms.push_back(1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count());
    if (std::getenv("PERISCALE_BENCH_VERBOSE"))
      std::fprintf(stderr, "step %d: %.2f ms, rebuilds so far %zu\n", n, ms.back(),
                   s.contact_rebuilds());
  }
  // PERISCALE_BENCH_CHECKPOINT=path: also time writing the checkpoint (median of 3; under
  // mpirun collective, each rank its own nodes) and, apart, the full gather of positions and
  // velocities (gathered_kinematics) that a rank-0 writer would need first.
  double ckpt_s = -1., sync_s = -1.;
  if (const char* path = std::getenv("PERISCALE_BENCH_CHECKPOINT")) {
    std::vector<double> w;
    for (int r = 0; r < 3; ++r) {
      MPI_Barrier(MPI_COMM_WORLD);
      auto a = std::chrono::steady_clock::now();
      s.write_checkpoint(path, "bench");
      MPI_Barrier(MPI_COMM_WORLD);
      w.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count());
    }
    std::sort(w.begin(), w.end());
    ckpt_s = w[1];
    MPI_Barrier(MPI_COMM_WORLD);
    auto a = std::chrono::steady_clock::now();
    const auto all = s.gathered_kinematics();
    MPI_Barrier(MPI_COMM_WORLD);
    (void)all;
    sync_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
  }
  double mean = 0.;
  for (double m : ms) mean += m / ms.size(); // includes the steps that rebuilt the contact list
  std::sort(ms.begin(), ms.end());
  const double med = ms[ms.size() / 2];
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  const double hb = double(s.half_bonds());
  const double rss = u.ru_maxrss / 1024.;
  double rss_max = rss;
  MPI_Allreduce(&rss, &rss_max, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
  const unsigned long long hash = s.state_hash(); // round the ranks, nothing gathered
  const auto own = s.owned_nodes();
  std::fprintf(stderr, "rank %d: nodes [%zu, %zu), peak RSS %.1f MB\n", rank, own[0], own[1], rss);
  MPI_Finalize();
  if (rank != 0) return 0;
  std::printf(
      "%s, %d threads x %d ranks: %zu nodes, %.0f half-bonds, setup %.2f s, dt %.3g s, mean %.2f "
      "ms/step, median %.2f (min %.2f, max %.2f), %zu contact rebuilds, %zu contact pairs\n",
      model.c_str(), omp_get_max_threads(), ranks, s.size(), hb, setup, s.dt(), mean, med,
      ms.front(), ms.back(), s.contact_rebuilds(), s.contact_pairs());
  std::printf("{\"bond_model\": \"%s\", \"threads\": %d, \"ms_per_step\": %.4g, "
              "\"ms_per_step_median\": %.4g, \"half_bond_updates_per_s\": %.4g, "
              "\"peak_rss_mb\": %.1f, \"nodes\": %zu, \"half_bonds\": %.0f, \"steps\": %d, "
              "\"contact_rebuilds\": %zu, \"ranks\": %d, \"peak_rss_mb_max_over_ranks\": %.1f, "
              "\"state_hash\": \"%llu\", \"dt_s\": %.6g, \"influence_function\": \"%s\", "
              "\"checkpoint_write_s\": %.4g, \"synchronize_s\": %.4g, \"joint_half_bonds\": %zu, "
              "\"setup_s\": %.4g, \"setup_peak_rss_mb_max_over_ranks\": %.1f}\n",
              model.c_str(), omp_get_max_threads(), mean, med, hb / (mean * 1e-3), rss, s.size(),
              hb, steps, s.contact_rebuilds(), ranks, rss_max, hash, s.dt(),
              to_string(opt.influence_function).c_str(), ckpt_s, sync_s, joint_half_bonds, setup,
              setup_rss);
}
