// Fixed lattice stencil vs a CSR neighbour list, side by side on the paper problem (0.5 mm,
// 144,000 nodes, horizon 3 h, elastic-brittle bonds intact, contact off): the force evaluation
// only, median of R repetitions on the same positions.
//   stencil: System::compute_forces() (half-bond kernel over per-offset rows, no index lists)
//   csr:     each node's own bonds from a compressed neighbour list (neighbour index and
//            stencil entry per bond, bond state per half-bond), gathered node by node, OpenMP
//            over nodes — the usual deterministic neighbour-list kernel (each bond from both ends)
// Usage: bench_neighbour_list [repetitions=20]. Threads from OMP_NUM_THREADS. Last line: JSON.
#include "periscale/peridynamics/system.h"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <vector>

using namespace periscale::peridynamics;

int main(int argc, char** argv) {
  const int reps = argc > 1 ? std::atoi(argv[1]) : 20;
  SolverOptions opt;
  opt.spacing = 0.5e-3;
  opt.bond_model = BondModel::elastic_brittle;
  opt.contact.enabled = false;
  BodySpec steel{
      "impactor", Material::steel_4340(), {-0.005, 0., 0.}, {0.005, 0.02, 0.02}, {100., 0., 0.}};
  BodySpec granite{
      "column", Material::westerly_granite(), {0., 0., 0.}, {0.04, 0.02, 0.02}, {0., 0., 0.}};
  System s({steel, granite}, opt);
  s.finalize();
  const std::size_t N = s.size(), K = s.stencil_size();
  // a small affine strain so that the stretches are not all zero
  for (std::size_t i = 0; i < N; ++i) s.px[i] = s.rx[i] * (1. + 1e-5);

  // CSR neighbour list of the present bonds
  std::vector<std::uint32_t> start(N + 1, 0), nbr;
  std::vector<std::uint8_t> entry, state;
  for (std::size_t i = 0; i < N; ++i) {
    const auto& b = s.bodies()[std::size_t(s.body_of(i))];
    for (std::size_t k = 0; k < K; ++k)
      if (s.bond_state[s.bond_slot(i, k)] != 2) {
        nbr.push_back(std::uint32_t(std::int64_t(i) + b.linear_offset[k]));
        entry.push_back(std::uint8_t(k));
        state.push_back(0);
      }
    start[i + 1] = std::uint32_t(nbr.size());
  }
  std::vector<std::vector<double>> weight(s.bodies().size(), std::vector<double>(K));
  std::vector<double> inv_len(K), s0(s.bodies().size()), inv_rho(N);
  for (std::size_t k = 0; k < K; ++k) inv_len[k] = 1. / s.stencil().length[k];
  for (std::size_t b = 0; b < s.bodies().size(); ++b) {
    const auto& m = s.bodies()[b].material;
    s0[b] = m.critical_stretch;
    for (std::size_t k = 0; k < K; ++k)
      weight[b][k] = micromodulus(m.bulk_modulus, s.horizon()) * s.stencil().volume_factor[k] *
                     s.node_volume();
  }
  for (std::size_t i = 0; i < N; ++i) inv_rho[i] = 1. / s.density[i];
  std::vector<double> ax(N), ay(N), az(N);
  auto csr_forces = [&] {
#pragma omp parallel for schedule(static)
    for (std::int64_t ii = 0; ii < std::int64_t(N); ++ii) {
      const std::size_t i = std::size_t(ii);
      const std::size_t b = std::size_t(s.body_of(i));
      const double* w = weight[b].data();
      const double s0b = s0[b];
      double fx = 0., fy = 0., fz = 0.;
      for (std::uint32_t p = start[i]; p < start[i + 1]; ++p) {
        const std::uint32_t j = nbr[p];
        const double dx = s.px[j] - s.px[i], dy = s.py[j] - s.py[i], dz = s.pz[j] - s.pz[i];
        const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
        const double st = r * inv_len[entry[p]] - 1.;
        const bool ok = state[p] == 0, fails = ok & (st > s0b);
        state[p] = fails ? 1 : state[p];
        const double coef = (ok & !fails) ? w[entry[p]] * st / r : 0.;
        fx += coef * dx;
        fy += coef * dy;
        fz += coef * dz;
      }
      ax[i] = fx * inv_rho[i];
      ay[i] = fy * inv_rho[i];
      az[i] = fz * inv_rho[i];
    }
  };
  auto median_ms = [&](auto&& f) {
    std::vector<double> t;
    f(); // warm-up
    for (int r = 0; r < reps; ++r) {
      const auto a = std::chrono::steady_clock::now();
      f();
      t.push_back(1e3 *
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count());
    }
    std::sort(t.begin(), t.end());
    return t[t.size() / 2];
  };
  // alternate the two so that both see the same machine state
  const double stencil1 = median_ms([&] { s.compute_forces(); });
  const double csr1 = median_ms(csr_forces);
  const double stencil2 = median_ms([&] { s.compute_forces(); });
  const double csr2 = median_ms(csr_forces);
  double maxdiff = 0., maxa = 0.; // the two kernels compute the same accelerations
  for (std::size_t i = 0; i < N; ++i) {
    maxdiff = std::max(maxdiff, std::abs(ax[i] - s.ax[i]));
    maxa = std::max(maxa, std::abs(s.ax[i]));
  }
  const double st = std::min(stencil1, stencil2), cs = std::min(csr1, csr2);
  const double list_mb = double(nbr.size() * 6 + start.size() * 4) / 1048576.;
  std::printf("{\"threads\": %d, \"nodes\": %zu, \"half_bonds\": %zu, \"stencil_ms\": %.3f, "
              "\"csr_ms\": %.3f, \"csr_over_stencil\": %.3f, \"csr_list_mb\": %.1f, "
              "\"max_rel_acceleration_difference\": %.3g}\n",
              omp_get_max_threads(), N, nbr.size(), st, cs, cs / st, list_mb, maxdiff / maxa);
  return 0;
}
