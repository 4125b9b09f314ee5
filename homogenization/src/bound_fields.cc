#include "periscale/homogenization/bound_fields.h"

#include "periscale/core/errors.h"
#include "periscale/core/hdf5_io.h"
#include "periscale/core/xdmf.h"
#include "periscale/homogenization/bounds.h"
#include "periscale/randomfields/field_io.h"

#include <omp.h>

#include <chrono>
#include <cmath>
#include <exception>
#include <filesystem>
#include <memory>
#include <sstream>

namespace periscale::homogenization {

BoundFields bound_fields(const Microstructure& m, std::size_t W, std::size_t stride,
                         const WindowOptions& o, const std::vector<BoundaryCondition>& bcs) {
  const auto t0 = std::chrono::steady_clock::now();
  m.validate();
  if (W == 0 || stride == 0) throw InvalidParameter("window/sizes", "0", ">= 1");
  if (double(W) < m.grain_size)
    throw InvalidParameter("window/sizes", std::to_string(W),
                           ">= the grain size (" + std::to_string(m.grain_size) +
                               " pixels): a window smaller than a grain has no mesoscale meaning");
  BoundFields f;
  f.dim = m.dim;
  f.physics = o.physics;
  f.window_pixels = W;
  f.stride = stride;
  f.pixel_size = m.pixel_size;
  f.bcs = bcs;
  for (int a = 0; a < 3; ++a) {
    if (a >= m.dim) continue;
    if (m.n[a] < W)
      throw InvalidParameter("window/sizes", std::to_string(W),
                             "<= " + std::to_string(m.n[a]) + " (the microstructure)");
    f.n[a] = (m.n[a] - W) / stride + 1;
  }
  const std::size_t N = f.size();
  const int nv = voigt_size(o.physics, m.dim);
  f.C.assign(bcs.size(), std::vector<double>(N * std::size_t(nv * nv), NAN));
  f.K_d.assign(N, NAN);
  f.K_t.assign(N, NAN);
  f.G_d.assign(N, NAN);
  f.G_t.assign(N, NAN);
  f.density.assign(N, NAN);
  // Windows are independent: solved on OpenMP threads, each writing only its own slots, so the
  // fields do not depend on the thread count or schedule. They ran in sequence while an
  // intermittent crash was blamed on threaded deal.II set-up; its backtrace (reproduced by the
  // test BoundFieldsOnThreadsEqualOneThreadBitForBit) is concurrent MPI collectives on
  // MPI_COMM_SELF from Trilinos objects, fixed in window_threads.h (SelfCommunicator). Without
  // MPI_THREAD_MULTIPLE no thread but the main one may call MPI, so then the windows stay in
  // sequence.
  WindowOptions wo = o;
  wo.concurrent_bcs = false; // the threads are spent on windows
  const bool threaded =
      N > 1 && omp_get_max_threads() > 1 && !omp_in_parallel() && mpi_allows_threads();
  std::exception_ptr failure; // exceptions must not leave the parallel region
  // Every window has the same shape: one WindowFamily per thread reuses the mesh, DoFs,
  // sparsity and constraints (bit-identical to solve_window; issue 15, window-stage speed).
  const std::array<std::size_t, 3> shape{W, W, m.dim == 3 ? W : 1};
  std::vector<std::unique_ptr<WindowFamily>> family(
      std::size_t(threaded ? omp_get_max_threads() : 1));
#pragma omp parallel for schedule(dynamic) if (threaded)
  for (std::size_t w = 0; w < N; ++w) {
    try {
      const std::size_t i = w / (f.n[1] * f.n[2]), j = (w / f.n[2]) % f.n[1], k = w % f.n[2];
      const auto win = m.window({i * stride, j * stride, k * stride}, shape);
      auto& fam = family[std::size_t(threaded ? omp_get_thread_num() : 0)];
      if (!fam) fam = std::make_unique<WindowFamily>(win, wo);
      const auto r = fam->solve(win, bcs);
      f.density[w] = r.density;
      for (std::size_t b = 0; b < bcs.size(); ++b) {
        const auto& t = r.tensors[b];
        const auto& src = bcs[b] == BoundaryCondition::t ? t.S : t.C;
        std::copy(src.begin(), src.end(), f.C[b].begin() + std::ptrdiff_t(w * src.size()));
        if (bcs[b] == BoundaryCondition::d) {
          f.K_d[w] = dilatational_modulus(t.C, o.physics, m.dim);
          if (o.physics == Physics::elasticity) f.G_d[w] = shear_modulus_d(t.C, m.dim);
        } else if (bcs[b] == BoundaryCondition::t) {
          f.K_t[w] = pressure_modulus(t.S, o.physics, m.dim);
          if (o.physics == Physics::elasticity) f.G_t[w] = shear_modulus_t(t.S, m.dim);
        }
      }
    } catch (...) {
#pragma omp critical(periscale_bound_field_failure)
      if (!failure) failure = std::current_exception();
    }
  }
  if (failure) std::rethrow_exception(failure);
  f.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return f;
}

void write_bound_fields(const std::string& path, const BoundFields& f,
                        const std::string& signature) {
  const std::vector<std::uint64_t> shape = f.dim == 3
                                               ? std::vector<std::uint64_t>{f.n[0], f.n[1], f.n[2]}
                                               : std::vector<std::uint64_t>{f.n[0], f.n[1]};
  auto h = h5::File::create(path);
  const std::string axes = f.dim == 3 ? " per window (i, j, k)" : " per window (i, j)";
  h.write("/K_d", shape, f.K_d.data(),
          {"Pa", "apparent bulk modulus K^d under displacement (essential) conditions" + axes});
  h.write("/K_t", shape, f.K_t.data(),
          {"Pa", "apparent bulk modulus K^t under traction (natural) conditions" + axes});
  h.write("/G_d", shape, f.G_d.data(), {"Pa", "apparent shear modulus G^d" + axes});
  h.write("/G_t", shape, f.G_t.data(), {"Pa", "apparent shear modulus G^t" + axes});
  h.write("/density", shape, f.density.data(),
          {"kg/m^3", "mean density of the window's voxels" + axes});
  for (std::size_t b = 0; b < f.bcs.size(); ++b)
    h.write("/C_" + to_string(f.bcs[b]),
            {f.size(), f.C[b].size() / std::max<std::size_t>(1, f.size())}, f.C[b].data(),
            {"Pa", "apparent stiffness tensor of each window (windows in storage order, the " +
                       std::string(f.dim == 3 ? "6 x 6" : "3 x 3") +
                       " Voigt matrix row after row) under " + to_string(f.bcs[b]) +
                       " boundary conditions"});
  h.attribute("/", "signature", signature);
  h.attribute("/", "window_pixels", std::int64_t(f.window_pixels));
  h.attribute("/", "stride_pixels", std::int64_t(f.stride));
  h.attribute("/", "pixel_size_m", f.pixel_size);
  h.attribute("/", "seconds", f.seconds);
  {
    const double d = double(f.stride) * f.pixel_size,
                 o0 = 0.5 * double(f.window_pixels) * f.pixel_size;
    const auto lat =
        randomfields::Lattice::make(f.dim, {f.n[0], f.n[1], f.dim == 3 ? f.n[2] : 1}, {d, d, d});
    const auto xyz = randomfields::lattice_coordinates(lat, {o0, o0, f.dim == 3 ? o0 : 0.});
    h.write("/window_centre_xyz_m", {f.size(), 3}, xyz.data(),
            {"m", "centre (x, y, z) of each window in storage order (N, 3)"});
  }
  h.commit();
  // XDMF: the window centres as a lattice (origin = centre of the first window), with
  // explicit coordinates so that it overlaps the impact snapshots of the same column
  const std::string name = std::filesystem::path(path).filename().string();
  xdmf::Grid g{"bound_fields", shape, {name, "/window_centre_xyz_m", {f.size(), 3}}, {}, NAN};
  for (const char* a : {"K_d", "K_t", "G_d", "G_t", "density"})
    g.attributes.push_back({a, {name, std::string("/") + a, shape}});
  xdmf::write(path.substr(0, path.size() - 3) + ".xdmf", "bound_fields", {g},
              xdmf::Collection::none);
}

} // namespace periscale::homogenization
