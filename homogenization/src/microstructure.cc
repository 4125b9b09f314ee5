#include "periscale/homogenization/microstructure.h"

#include "periscale/core/errors.h"
#include "periscale/core/hdf5_io.h"
#include "periscale/randomfields/circulant_embedding.h"
#include "periscale/randomfields/rng.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace periscale::homogenization {

void Phase::validate(const std::string& pre) const {
  if (ogden_mu.size() != ogden_alpha.size())
    throw InvalidParameter(pre + "/ogden_alpha", std::to_string(ogden_alpha.size()) + " values",
                           "one exponent per ogden_mu (" + std::to_string(ogden_mu.size()) + ")");
  if (ogden_mu.size() > 8)
    throw InvalidParameter(pre + "/ogden_mu", std::to_string(ogden_mu.size()) + " terms",
                           "at most 8 terms");
  double g = 0.;
  for (std::size_t p = 0; p < ogden_mu.size(); ++p) {
    const double a = ogden_alpha[p], m = ogden_mu[p];
    if (!std::isfinite(a) || a == 0. || std::abs(a) > 100.)
      throw InvalidParameter(pre + "/ogden_alpha", format_double(a), "nonzero, |alpha| <= 100");
    // mu_p alpha_p > 0 term by term: every term adds stiffness (Ogden's stability condition)
    if (!std::isfinite(m) || !(m * a > 0.))
      throw InvalidParameter(pre + "/ogden_mu", format_double(m),
                             "the sign of its alpha (mu_p alpha_p > 0)");
    g += 0.5 * m * a;
  }
  if (ogden() && std::abs(g - shear_modulus) > 1e-12 * g)
    throw InvalidParameter(pre + "/shear_modulus", format_double(shear_modulus),
                           "sum_p mu_p alpha_p / 2 = " + format_double(g) +
                               " (the Ogden phase's initial shear modulus)");
  require_in_range(pre + "/conductivity", conductivity, 0., INFINITY, true);
  require_in_range(pre + "/bulk_modulus", bulk_modulus, 0., INFINITY, true);
  require_in_range(pre + "/shear_modulus", shear_modulus, 0., INFINITY, true);
  require_in_range(pre + "/density", density, 0., INFINITY, true);
  if (cubic) {
    // positive definiteness of a cubic crystal: c44 > 0, c11 > |c12|, c11 + 2 c12 > 0
    require_in_range(pre + "/c44", c44, 0., INFINITY, true);
    require_in_range(pre + "/c11", c11, std::abs(c12), INFINITY, true);
    require_in_range(pre + "/c12", c12, -0.5 * c11, INFINITY, true);
  }
}

Phase Phase::ogden_phase(const std::string& name, const std::vector<double>& mu,
                         const std::vector<double>& alpha, double K, bool isochoric) {
  Phase p;
  p.name = name;
  p.ogden_mu = mu;
  p.ogden_alpha = alpha;
  p.ogden_isochoric = isochoric;
  p.shear_modulus = 0.;
  for (std::size_t i = 0; i < std::min(mu.size(), alpha.size()); ++i)
    p.shear_modulus += 0.5 * mu[i] * alpha[i];
  p.bulk_modulus = K;
  p.conductivity = K;
  p.validate(name);
  return p;
}

Phase Phase::tantalum() {
  Phase p;
  p.name = "tantalum";
  p.cubic = true;
  p.c11 = 266e9;
  p.c12 = 158e9;
  p.c44 = 87e9;
  p.bulk_modulus = (p.c11 + 2 * p.c12) / 3.;
  p.shear_modulus = p.c44;
  p.conductivity = 57.5; // W/(m K)
  p.density = 16650.;
  return p;
}

double Microstructure::volume_fraction(int p) const {
  return double(std::count(phase.begin(), phase.end(), p)) / double(phase.size());
}

double Microstructure::mean_density() const {
  double s = 0.;
  for (auto p : phase) s += phases[std::size_t(p)].density;
  return s / double(phase.size());
}

void Microstructure::validate() const {
  if (dim < 2 || dim > 3)
    throw InvalidParameter("microstructure/dim", std::to_string(dim), "2 or 3");
  if (phase.size() != size() || size() == 0)
    throw InvalidParameter("Microstructure.phase (pixels)", std::to_string(phase.size()),
                           std::to_string(size()) + " phase ids");
  for (std::size_t q = 0; q < phases.size(); ++q) phases[q].validate("phase_" + std::to_string(q));
  for (auto p : phase)
    if (p < 0 || std::size_t(p) >= phases.size())
      throw InvalidParameter("Microstructure.phase (phase id)", std::to_string(p),
                             "[0, " + std::to_string(phases.size()) + ")");
  require_in_range("microstructure/pixel_size", pixel_size, 0., INFINITY, true);
}

Microstructure Microstructure::window(std::array<std::size_t, 3> first,
                                      std::array<std::size_t, 3> sz) const {
  Microstructure w = *this;
  for (int a = 0; a < 3; ++a) {
    if (a >= dim) {
      first[a] = 0;
      sz[a] = 1;
    }
    if (sz[a] == 0 || first[a] + sz[a] > n[a])
      throw InvalidParameter("Microstructure::window(size)", std::to_string(first[a] + sz[a]),
                             "<= " + std::to_string(n[a]) + " pixels (the microstructure)");
  }
  w.n = sz;
  w.phase.assign(w.size(), 0);
  if (!grain.empty()) w.grain.assign(w.size(), 0);
  for (std::size_t i = 0; i < sz[0]; ++i)
    for (std::size_t j = 0; j < sz[1]; ++j)
      for (std::size_t k = 0; k < sz[2]; ++k) {
        const std::size_t src = index(first[0] + i, first[1] + j, first[2] + k);
        w.phase[w.index(i, j, k)] = phase[src];
        if (!grain.empty()) w.grain[w.index(i, j, k)] = grain[src];
      }
  return w;
}

namespace {
Microstructure blank(int dim, std::size_t nside, std::vector<Phase> phases) {
  if (dim < 2 || dim > 3)
    throw InvalidParameter("microstructure/dim", std::to_string(dim), "2 or 3");
  if (nside == 0) throw InvalidParameter("microstructure side (pixels)", "0", ">= 1");
  Microstructure m;
  m.dim = dim;
  m.n = {nside, nside, dim == 3 ? nside : 1};
  m.phase.assign(m.size(), 0);
  m.phases = std::move(phases);
  return m;
}
} // namespace

Microstructure random_checkerboard(int dim, std::size_t g, std::size_t ppg, double p,
                                   const Phase& a, const Phase& b, std::uint64_t seed) {
  require_in_range("microstructure/volume_fraction", p, 0., 1.);
  if (ppg == 0) throw InvalidParameter("microstructure/pixels_per_grain", "0", ">= 1");
  Microstructure m = blank(dim, g * ppg, {a, b});
  m.grain_size = double(ppg);
  const std::size_t gz = dim == 3 ? g : 1;
  for (std::size_t i = 0; i < m.n[0]; ++i)
    for (std::size_t j = 0; j < m.n[1]; ++j)
      for (std::size_t k = 0; k < m.n[2]; ++k) {
        const std::size_t cell = ((i / ppg) * g + j / ppg) * gz + (dim == 3 ? k / ppg : 0);
        randomfields::Xoshiro256pp r(randomfields::stream_key(seed, 0x43484b52ull, cell));
        m.phase[m.index(i, j, k)] = r.uniform_open() < p ? 1 : 0;
      }
  return m;
}

Microstructure voronoi_polycrystal(int dim, std::size_t nside, std::size_t grains,
                                   const Phase& crystal, std::uint64_t seed) {
  if (grains == 0) throw InvalidParameter("voronoi_polycrystal(grains)", "0", ">= 1");
  Microstructure m = blank(dim, nside, {crystal});
  randomfields::Xoshiro256pp r(randomfields::stream_key(seed, 0x564f524full));
  std::vector<std::array<double, 3>> seeds(grains);
  for (auto& s : seeds)
    for (int a = 0; a < 3; ++a) s[a] = a < dim ? r.uniform_open() * double(nside) : 0.5;
  m.orientation.resize(grains);
  for (auto& o : m.orientation) {
    // uniform on SO(3): phi1, phi2 uniform, cos(Phi) uniform; 2D: rotation about z only
    o = {2 * M_PI * r.uniform_open(), dim == 3 ? std::acos(2 * r.uniform_open() - 1) : 0.,
         dim == 3 ? 2 * M_PI * r.uniform_open() : 0.};
  }
  m.grain.assign(m.size(), 0);
  for (std::size_t i = 0; i < m.n[0]; ++i)
    for (std::size_t j = 0; j < m.n[1]; ++j)
      for (std::size_t k = 0; k < m.n[2]; ++k) {
        const std::array<double, 3> x{i + 0.5, j + 0.5, dim == 3 ? k + 0.5 : 0.5};
        std::size_t best = 0;
        double bd = INFINITY;
        for (std::size_t s = 0; s < grains; ++s) {
          double d = 0;
          for (int a = 0; a < dim; ++a) d += (x[a] - seeds[s][a]) * (x[a] - seeds[s][a]);
          if (d < bd) bd = d, best = s;
        }
        m.grain[m.index(i, j, k)] = std::int32_t(best);
      }
  m.grain_size = std::pow(double(m.size()) / double(grains), 1. / dim);
  return m;
}

Microstructure random_inclusions(int dim, std::size_t nside, double rad, double p,
                                 const Phase& matrix, const Phase& inc, std::uint64_t seed,
                                 bool periodic) {
  require_in_range("microstructure/volume_fraction", p, 0., 0.6);
  require_in_range("random_inclusions(radius) [pixels]", rad, 0.5, double(nside) / 2);
  Microstructure m = blank(dim, nside, {matrix, inc});
  m.grain_size = 2 * rad;
  randomfields::Xoshiro256pp r(randomfields::stream_key(seed, 0x494e434cull));
  std::vector<std::array<double, 3>> centres;
  const double box = double(nside);
  auto gap = [&](double a, double b) { // per axis; minimum image when periodic
    double g = a - b;
    if (periodic) g -= box * std::round(g / box);
    return g;
  };
  const double vol = dim == 2 ? M_PI * rad * rad : 4. / 3. * M_PI * rad * rad * rad;
  double target = p * double(m.size());
  if (periodic) { // a whole number of disks with expectation p * box / vol (not rounded up)
    const double n = target / vol, whole = std::floor(n);
    target = (whole + (r.uniform_open() < n - whole ? 1. : 0.)) * vol;
  }
  std::size_t fails = 0;
  while (double(centres.size()) * vol < target && fails < 100000) {
    std::array<double, 3> c{r.uniform_open() * nside, r.uniform_open() * nside,
                            dim == 3 ? r.uniform_open() * nside : 0.};
    bool ok = true;
    for (const auto& q : centres) {
      double d = 0;
      for (int a = 0; a < dim; ++a) d += gap(c[a], q[a]) * gap(c[a], q[a]);
      if (d < 4 * rad * rad) ok = false;
    }
    if (ok)
      centres.push_back(c), fails = 0;
    else
      ++fails;
  }
  for (std::size_t i = 0; i < m.n[0]; ++i)
    for (std::size_t j = 0; j < m.n[1]; ++j)
      for (std::size_t k = 0; k < m.n[2]; ++k) {
        const std::array<double, 3> x{i + 0.5, j + 0.5, dim == 3 ? k + 0.5 : 0.};
        for (const auto& q : centres) {
          double d = 0;
          for (int a = 0; a < dim; ++a) d += gap(x[a], q[a]) * gap(x[a], q[a]);
          if (d <= rad * rad) {
            m.phase[m.index(i, j, k)] = 1;
            break;
          }
        }
      }
  return m;
}

Microstructure thresholded_gaussian(int dim, std::size_t nside, double lc, double p, const Phase& a,
                                    const Phase& b, std::uint64_t seed, bool exact_fraction) {
  require_in_range("microstructure/volume_fraction", p, 0., 1.);
  Microstructure m = blank(dim, nside, {a, b});
  m.grain_size = lc;
  const auto lat = randomfields::Lattice::make(dim, m.n, {1., 1., 1.});
  randomfields::EmbeddingOptions eo;
  eo.allow_approximation = true;
  randomfields::GaussianFieldGenerator gen(
      randomfields::CorrelationModel::with_correlation_length(
          {randomfields::CorrelationFamily::stable, 1., 2.}, lc),
      lat, eo);
  auto z = gen.realization(seed, 0);
  double thr = 0.;
  if (exact_fraction) {
    auto sorted = z;
    const std::size_t q =
        std::min(sorted.size() - 1, std::size_t((1. - p) * double(sorted.size())));
    std::nth_element(sorted.begin(), sorted.begin() + std::ptrdiff_t(q), sorted.end());
    thr = sorted[q];
  } else { // P(Z > thr) = p for a standard normal Z: bisection on erfc
    double lo = -40., hi = 40.;
    for (int it = 0; it < 200; ++it) {
      const double mid = 0.5 * (lo + hi);
      (0.5 * std::erfc(mid / std::sqrt(2.)) > p ? lo : hi) = mid;
    }
    thr = 0.5 * (lo + hi);
  }
  for (std::size_t i = 0; i < z.size(); ++i) m.phase[i] = z[i] >= thr && p > 0 ? 1 : 0;
  return m;
}

Microstructure read_microstructure_h5(const std::string& file, const std::string& dataset,
                                      const std::vector<Phase>& phases, double pixel_size) {
  std::vector<std::uint64_t> shape;
  const auto v = h5::File::open_read(file).read_doubles(dataset, &shape);
  if (shape.size() < 2 || shape.size() > 3)
    throw InvalidParameter("microstructure/hdf5_dataset", file + ":" + dataset,
                           "a 2D or 3D array of phase ids");
  Microstructure m;
  m.dim = int(shape.size());
  m.n = {shape[0], shape[1], shape.size() == 3 ? shape[2] : 1};
  m.phases = phases;
  m.pixel_size = pixel_size;
  m.phase.resize(v.size());
  const std::string where = file + ":" + dataset;
  for (std::size_t i = 0; i < v.size(); ++i) {
    // ids are integers in [0, phases): NaN, inf, 1e20 or 0.6 are a wrong file, not a phase
    if (!std::isfinite(v[i]) || v[i] != std::floor(v[i]) || v[i] < 0. ||
        v[i] >= double(phases.size())) {
      std::ostringstream val;
      val << v[i] << " at flat index " << i;
      throw InvalidParameter("microstructure/hdf5_file", where,
                             "integer phase ids 0.." + std::to_string(phases.size() - 1) +
                                 " (this window type has " + std::to_string(phases.size()) +
                                 " phases)",
                             "phase id " + val.str());
    }
    m.phase[i] = std::int32_t(v[i]);
  }
  m.validate();
  return m;
}

} // namespace periscale::homogenization

namespace periscale::homogenization {

Microstructure random_multiphase_checkerboard(int dim, std::array<std::size_t, 3> g,
                                              std::size_t ppg, const std::vector<double>& f,
                                              const std::vector<Phase>& phases,
                                              std::uint64_t seed) {
  if (dim < 2 || dim > 3)
    throw InvalidParameter("microstructure/dim", std::to_string(dim), "2 or 3");
  if (ppg == 0) throw InvalidParameter("microstructure/pixels_per_grain", "0", ">= 1");
  if (f.size() != phases.size() || f.empty())
    throw InvalidParameter("microstructure/volume_fractions", std::to_string(f.size()) + " values",
                           std::to_string(phases.size()) + " (one per phase)");
  double sum = 0.;
  for (double x : f) {
    require_in_range("microstructure/volume_fractions", x, 0., 1.);
    sum += x;
  }
  if (std::abs(sum - 1.) > 1e-9)
    throw InvalidParameter("microstructure/volume_fractions", std::to_string(sum), "a sum of 1");
  Microstructure m;
  m.dim = dim;
  if (dim == 2) g[2] = 1;
  m.n = {g[0] * ppg, g[1] * ppg, dim == 3 ? g[2] * ppg : 1};
  m.phases = phases;
  m.grain_size = double(ppg);
  m.phase.assign(m.size(), 0);
  for (std::size_t i = 0; i < m.n[0]; ++i)
    for (std::size_t j = 0; j < m.n[1]; ++j)
      for (std::size_t k = 0; k < m.n[2]; ++k) {
        const std::size_t cell = ((i / ppg) * g[1] + j / ppg) * g[2] + (dim == 3 ? k / ppg : 0);
        randomfields::Xoshiro256pp r(randomfields::stream_key(seed, 0x4d504348ull, cell));
        const double u = r.uniform_open();
        double acc = 0.;
        int q = int(f.size()) - 1;
        for (std::size_t p = 0; p < f.size(); ++p)
          if (u < (acc += f[p])) {
            q = int(p);
            break;
          }
        m.phase[m.index(i, j, k)] = q;
      }
  return m;
}

std::vector<Phase> granite_minerals() {
  auto mk = [](const char* n, double K, double G, double rho) {
    Phase p;
    p.name = n;
    p.bulk_modulus = K;
    p.shear_modulus = G;
    p.density = rho;
    p.conductivity = K;
    return p;
  };
  return {mk("quartz", 37.0e9, 44.0e9, 2650.), mk("plagioclase", 75.6e9, 25.6e9, 2630.),
          mk("k_feldspar", 46.8e9, 27.3e9, 2560.), mk("biotite", 59.7e9, 42.3e9, 3050.)};
}

std::vector<double> granite_fractions() {
  return {0.30, 0.35, 0.30, 0.05};
}

} // namespace periscale::homogenization
