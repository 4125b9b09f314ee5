// Apparent tensors of mesoscale windows (paper Sec. 3) on deal.II: the local stiffness of a
// pixel, one window's BC types on a WindowSolver (window_solver.h), the serial and distributed
// entry points, and WindowFamily (one mesh for many windows of one shape).
#include "window_solver.h"
#include "window_threads.h"

#include "periscale/core/errors.h"

#include <p4est_base.h>
#include <sc.h>

#include <mpi.h>
#include <omp.h>

#include <chrono>
#include <cmath>
#include <exception>
#include <memory>
#include <mutex>

namespace periscale::homogenization {

using detail::voigt_pair;
using detail::WindowSolver;

int voigt_size(Physics p, int dim) {
  return p == Physics::scalar ? dim : (dim == 2 ? 3 : 6);
}
const ApparentTensor& WindowResult::get(BoundaryCondition bc) const {
  for (const auto& t : tensors)
    if (t.bc == bc) return t;
  throw std::logic_error("boundary condition not solved: " + to_string(bc));
}

namespace {

// Cubic crystal rotated by Euler angles (ZXZ), as a 6x6 Voigt matrix (3D index order).
std::vector<double> rotated_cubic(const Phase& ph, const std::array<double, 3>& e) {
  const double c1 = std::cos(e[0]), s1 = std::sin(e[0]), c = std::cos(e[1]), s = std::sin(e[1]),
               c2 = std::cos(e[2]), s2 = std::sin(e[2]);
  const double R[3][3] = {{c1 * c2 - s1 * s2 * c, -c1 * s2 - s1 * c2 * c, s1 * s},
                          {s1 * c2 + c1 * s2 * c, -s1 * s2 + c1 * c2 * c, -c1 * s},
                          {s2 * s, c2 * s, c}};
  auto C0 = [&](int i, int j, int k, int l) {
    if (i == j && k == l) return i == k ? ph.c11 : ph.c12;
    if ((i == k && j == l) || (i == l && j == k)) return ph.c44;
    return 0.;
  };
  std::vector<double> V(36, 0.);
  for (int v = 0; v < 6; ++v)
    for (int w = 0; w < 6; ++w) {
      const auto [i, j] = voigt_pair(v, 3);
      const auto [k, l] = voigt_pair(w, 3);
      double sum = 0.;
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b)
          for (int cc = 0; cc < 3; ++cc)
            for (int d = 0; d < 3; ++d) {
              const double t = C0(a, b, cc, d);
              if (t != 0.) sum += R[i][a] * R[j][b] * R[k][cc] * R[l][d] * t;
            }
      V[std::size_t(v * 6 + w)] = sum;
    }
  return V;
}

} // namespace

std::vector<double> local_stiffness(const Microstructure& m, std::size_t pixel, Physics p) {
  const Phase& ph = m.phases.at(std::size_t(m.phase.at(pixel)));
  const int dim = m.dim, nv = voigt_size(p, dim);
  std::vector<double> D(std::size_t(nv * nv), 0.);
  if (p == Physics::scalar) {
    for (int i = 0; i < nv; ++i) D[std::size_t(i * nv + i)] = ph.conductivity;
    return D;
  }
  std::vector<double> D3(36, 0.);
  if (ph.cubic) {
    const std::array<double, 3> e = m.grain.empty() || m.orientation.empty()
                                        ? std::array<double, 3>{0., 0., 0.}
                                        : m.orientation.at(std::size_t(m.grain.at(pixel)));
    D3 = rotated_cubic(ph, e);
  } else {
    const double G = ph.shear_modulus, lambda = ph.bulk_modulus - 2. * G / 3.;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) D3[std::size_t(i * 6 + j)] = lambda + (i == j ? 2 * G : 0.);
    for (int i = 3; i < 6; ++i) D3[std::size_t(i * 6 + i)] = G;
  }
  if (dim == 3) return D3;
  const int keep[3] = {0, 1, 5}; // plane strain: 11, 22, 12
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) D[std::size_t(a * 3 + b)] = D3[std::size_t(keep[a] * 6 + keep[b])];
  return D;
}

bool mpi_allows_threads() {
  int init = 0;
  MPI_Initialized(&init);
  if (!init) return true;
  int level = MPI_THREAD_SINGLE;
  MPI_Query_thread(&level);
  return level == MPI_THREAD_MULTIPLE;
}

namespace {

template <int dim>
WindowResult solve_with(WindowSolver<dim>& s, const Microstructure& m, const WindowOptions& o,
                        const std::vector<BoundaryCondition>& bcs, bool distributed,
                        std::chrono::steady_clock::time_point t0);

template <int dim>
WindowResult solve_dim(const Microstructure& m, const WindowOptions& o,
                       const std::vector<BoundaryCondition>& bcs, MPI_Comm comm, bool distributed) {
  const auto t0 = std::chrono::steady_clock::now();
  detail::disable_trilinos_stacked_timer();
  WindowSolver<dim> s(m, o, comm, distributed);
  s.set_materials(m);
  s.prepare(bcs);
  return solve_with(s, m, o, bcs, distributed, t0);
}

// The BC types of one window on a prepared solver (mesh, materials and constraints set).
template <int dim>
WindowResult solve_with(WindowSolver<dim>& s, const Microstructure& m, const WindowOptions& o,
                        const std::vector<BoundaryCondition>& bcs, bool distributed,
                        std::chrono::steady_clock::time_point t0) {
  WindowResult r;
  r.dofs = s.dofs();
  r.cells = s.cells();
  r.density = m.mean_density();
  // The boundary-condition types are independent solves over shared read-only data: run them
  // concurrently when threads are free and the window is large (small windows are already
  // spread over threads by the callers). Each result depends only on its own solve. Distributed
  // solves stay in sequence: their collective MPI calls must come in the same order on all ranks.
  r.tensors.resize(bcs.size());
  const bool concurrent = !distributed && o.concurrent_bcs && s.dofs() > 20000 &&
                          omp_get_max_threads() > 1 && !omp_in_parallel();
  std::exception_ptr failure; // exceptions must not leave the parallel region
#pragma omp parallel for schedule(dynamic) if (concurrent)
  for (std::size_t b = 0; b < bcs.size(); ++b) {
    try {
      r.tensors[b] = s.solve(bcs[b]);
    } catch (...) {
#pragma omp critical(periscale_window_failure)
      if (!failure) failure = std::current_exception();
    }
  }
  if (failure) std::rethrow_exception(failure);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

void validate_window_options(const Microstructure& m, const WindowOptions& o) {
  m.validate();
  if (o.elements_per_pixel < 1)
    throw InvalidParameter("window/elements_per_pixel", std::to_string(o.elements_per_pixel),
                           ">= 1");
}

} // namespace

WindowResult solve_window(const Microstructure& m, const WindowOptions& o,
                          const std::vector<BoundaryCondition>& bcs) {
  validate_window_options(m, o);
  return m.dim == 2 ? solve_dim<2>(m, o, bcs, MPI_COMM_SELF, false)
                    : solve_dim<3>(m, o, bcs, MPI_COMM_SELF, false);
}

WindowResult solve_window_distributed(const Microstructure& m, const WindowOptions& o,
                                      const std::vector<BoundaryCondition>& bcs, MPI_Comm comm) {
  validate_window_options(m, o);
  // deal.II's MPI_InitFinalize would quiet p4est's log; our programs initialize MPI themselves
  static std::once_flag quiet;
  std::call_once(quiet, [] {
    sc_init(MPI_COMM_WORLD, 0, 0, nullptr, SC_LP_SILENT);
    p4est_init(nullptr, SC_LP_SILENT);
  });
  if (o.solver == LinearSolver::direct)
    throw InvalidParameter("window/solver", "direct",
                           "automatic|cg_amg (a distributed window is solved with CG + AMG)");
  return m.dim == 2 ? solve_dim<2>(m, o, bcs, comm, true) : solve_dim<3>(m, o, bcs, comm, true);
}

struct WindowFamily::Impl {
  WindowOptions options;
  std::unique_ptr<WindowSolver<2>> s2;
  std::unique_ptr<WindowSolver<3>> s3;
  std::vector<BoundaryCondition> prepared;
};

WindowFamily::WindowFamily(const Microstructure& shape, const WindowOptions& o)
    : impl_(std::make_unique<Impl>()) {
  validate_window_options(shape, o);
  detail::disable_trilinos_stacked_timer();
  impl_->options = o;
  if (shape.dim == 2)
    impl_->s2 = std::make_unique<WindowSolver<2>>(shape, o, MPI_COMM_SELF, false);
  else
    impl_->s3 = std::make_unique<WindowSolver<3>>(shape, o, MPI_COMM_SELF, false);
  if (impl_->s2) impl_->s2->use_dense_direct(true);
  if (impl_->s3) impl_->s3->use_dense_direct(true);
}
WindowFamily::~WindowFamily() = default;
WindowFamily::WindowFamily(WindowFamily&&) noexcept = default;

WindowResult WindowFamily::solve(const Microstructure& m,
                                 const std::vector<BoundaryCondition>& bcs) {
  const auto t0 = std::chrono::steady_clock::now();
  m.validate();
  auto run = [&](auto& s) {
    s.set_materials(m); // throws if m has another shape than the family
    if (bcs != impl_->prepared) {
      s.prepare(bcs);
      impl_->prepared = bcs;
    }
    return solve_with(s, m, impl_->options, bcs, false, t0);
  };
  return impl_->s2 ? run(*impl_->s2) : run(*impl_->s3);
}

} // namespace periscale::homogenization
