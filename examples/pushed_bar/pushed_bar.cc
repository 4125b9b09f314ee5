// Example: a granite bar pushed at one end, against 1-D wave theory (a problem that is not the
// paper's, posed through the library: a body, two boundary conditions, a probe).
//
//   build/bin/example_pushed_bar [OUTPUT_DIR] [push_speed_m_s]
//
// A bar of 90 x 4 x 4 nodes (h = 1 mm, Table 1 granite made unbreakable) has its lateral motion
// restrained (uniaxial strain: a 1-D problem) and its first three layers pushed along +x at
// v (default 0.5 m/s) from t = 0. 1-D wave theory (e.g. Kolsky, Stress Waves in Solids, 1963,
// ch. 3; Graff, Wave Motion in Elastic Solids, 1975, sec. 2.1): a front runs at c, behind it the
// bar moves at v under the stress rho c v, so the push needs the force F = rho c v A; the
// boundary's work F v t splits evenly into kinetic and elastic energy; reflected at the free
// end x = L the front leaves that end moving at 2 v. Here c is the bar's lattice long-wave
// speed sqrt(M / rho), M the cross-section mean of 1/2 sum_j c_bond xi_x^4 / |xi|^3 V over the
// bonds each node has (the lateral faces have lost bonds). Writes OUTPUT_DIR/load_time.csv and
// OUTPUT_DIR/report.md (both complete or absent: written to a temporary name, then renamed).
#include "periscale/core/errors.h"
#include "periscale/core/hdf5_io.h"
#include "periscale/peridynamics/system.h"

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <string>

using namespace periscale;
using namespace periscale::peridynamics;

namespace {
constexpr double h = 1e-3;
constexpr std::size_t nx = 90, ny = 4, nz = 4;

double mean_vx(const System& s, double x0, double x1) {
  double v = 0.;
  std::size_t n = 0;
  for (std::size_t i = 0; i < s.size(); ++i)
    if (s.rx[i] >= x0 && s.rx[i] < x1) {
      v += s.vx[i];
      ++n;
    }
  return v / double(n);
}

// the bar's 1-D long-wave modulus under uniaxial strain (see the header)
double bar_modulus(const System& s, double bulk_modulus) {
  const double cm = micromodulus(bulk_modulus, s.lattice().horizon());
  double M = 0.;
  for (std::size_t iy = 0; iy < ny; ++iy)
    for (std::size_t iz = 0; iz < nz; ++iz)
      for (const auto& o : s.lattice().stencil().offset) {
        const long jy = long(iy) + o[1], jz = long(iz) + o[2];
        if (jy < 0 || jz < 0 || jy >= long(ny) || jz >= long(nz)) continue;
        const double x = o[0] * h,
                     r = std::sqrt(double(o[0] * o[0] + o[1] * o[1] + o[2] * o[2])) * h;
        M += 0.5 * cm * x * x * x * x / (r * r * r) * h * h * h;
      }
  return M / double(ny * nz);
}

int run(const std::string& out, double v) {
  require_in_range("push_speed_m_s", v, 0., 100., true);
  const auto t_start = std::chrono::steady_clock::now();
  BodySpec bar;
  bar.name = "bar";
  bar.material = Material::westerly_granite();
  bar.material.critical_stretch = 1.; // elastic: the waves alone
  bar.size = {nx * h, ny * h, nz * h};
  SolverOptions o;
  o.spacing = h;
  o.bond_model = BondModel::elastic_brittle;
  o.contact.enabled = false;
  o.partial_volume = PartialVolume::none;
  System sys({bar}, o);
  PrescribedMotion lateral; // no lateral motion anywhere: uniaxial strain
  lateral.name = "lateral";
  lateral.region = Shape::box({-h, -h, -h}, {(nx + 2) * h, (ny + 2) * h, (nz + 2) * h});
  lateral.constrained = {false, true, true};
  PrescribedMotion push; // the first three layers (the horizon's depth) at v along +x
  push.name = "push";
  push.region = Shape::box({-h, -h, -h}, {4 * h, (ny + 2) * h, (nz + 2) * h});
  push.constrained = {true, false, false};
  push.value = {v, 0., 0.};
  sys.add_boundary(lateral);
  sys.add_boundary(push);
  sys.finalize();

  const double rho = bar.material.density, A = double(ny * nz) * h * h, L = double(nx) * h;
  const double c = std::sqrt(bar_modulus(sys, bar.material.bulk_modulus) / rho);
  const double F_theory = rho * c * v * A;
  const double E0 = sys.energies().total(), P0 = sys.momentum()[0];
  const double t_reflected = 1.15 * L / c, t_before = 0.8 * L / c;
  std::ostringstream csv;
  csv << std::setprecision(10)
      << "time_s,push_reaction_N,rho_c_v_A_N,boundary_work_J,energy_change_J,kinetic_J,"
         "elastic_J,momentum_x_kg_m_s,reaction_impulse_kg_m_s\n";
  double impulse = 0., F_sum = 0.;
  std::size_t F_n = 0;
  double v_behind = NAN, kinetic_over_elastic = NAN, energy_over_work = NAN;
  while (sys.time() < t_reflected) {
    sys.step();
    const double F = sys.boundary_reactions()[1][0];
    impulse += F * sys.dt();
    if (sys.time() > 0.3 * t_before && sys.time() < t_before) {
      F_sum += F;
      ++F_n;
    }
    if (sys.steps_done() % 5 == 0) {
      const auto E = sys.energies();
      csv << sys.time() << "," << F << "," << F_theory << "," << E.boundary_work << ","
          << E.total() - E0 << "," << E.kinetic << "," << E.elastic << "," << sys.momentum()[0] - P0
          << "," << impulse << "\n";
    }
    if (std::isnan(v_behind) && sys.time() >= t_before) {
      v_behind = mean_vx(sys, 10e-3, 25e-3);
      const auto E = sys.energies();
      kinetic_over_elastic = E.kinetic / E.elastic;
      energy_over_work = (E.total() - E0) / E.boundary_work;
    }
  }
  const double F_mean = F_sum / double(F_n);
  const double v_end = mean_vx(sys, L - 8e-3, L);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  std::filesystem::create_directories(out);
  h5::write_text_atomic((std::filesystem::path(out) / "load_time.csv").string(), csv.str());
  std::ostringstream md;
  md << std::setprecision(4) << "# Pushed bar against 1-D wave theory\n\n"
     << "Granite bar " << nx << " x " << ny << " x " << nz << " nodes, h = " << h * 1e3
     << " mm, lateral motion restrained, first 3 layers pushed at v = " << v << " m/s; "
     << sys.steps_done() << " steps of " << sys.dt() * 1e9 << " ns; " << seconds << " s wall.\n\n"
     << "| quantity | computed | 1-D wave theory |\n|---|---|---|\n"
     << "| push force before the reflection [N] (mean over 0.24-0.8 L/c) | " << F_mean
     << " | rho c v A = " << F_theory << " |\n"
     << "| particle velocity behind the front at 0.8 L/c [m/s] | " << v_behind << " | v = " << v
     << " |\n"
     << "| kinetic / elastic energy at 0.8 L/c | " << kinetic_over_elastic << " | 1 |\n"
     << "| energy change / boundary work at 0.8 L/c | " << energy_over_work
     << " | 1 (conservation of energy) |\n"
     << "| x-momentum / reaction impulse at the end | " << (sys.momentum()[0] - P0) / impulse
     << " | 1 (conservation of momentum) |\n"
     << "| free-end velocity after the reflection, 1.15 L/c [m/s] | " << v_end
     << " | 2 v = " << 2. * v << " |\n\n"
     << "c = sqrt(M / rho) = " << c
     << " m/s: the bar's lattice long-wave speed (the continuum bulk value sqrt(9K / (5 rho)) is "
     << std::sqrt(9. * bar.material.bulk_modulus / (5. * rho))
     << " m/s; the nodes near the lateral faces have fewer bonds). `load_time.csv`: the push "
        "force against time (every 5th step) beside rho c v A, the boundary work and the energy "
        "and momentum the bar gained.\n";
  h5::write_text_atomic((std::filesystem::path(out) / "report.md").string(), md.str());
  std::cout << md.str();
  return 0;
}
} // namespace

int main(int argc, char** argv) {
  try {
    const std::string out = argc > 1 ? argv[1] : "results/pushed_bar";
    double v = 0.5;
    if (argc > 2) {
      char* end = nullptr;
      v = std::strtod(argv[2], &end);
      if (end == argv[2] || *end != '\0')
        throw InvalidParameter("push_speed_m_s", argv[2], "a number in (0, 100] m/s");
    }
    return run(out, v);
  } catch (const std::exception& e) {
    std::cerr << "example_pushed_bar: error: " << e.what() << std::endl;
    return 1;
  }
}
