#include "periscale/peridynamics/heterogeneity.h"

#include "periscale/peridynamics/bond_models.h"

#include "periscale/core/errors.h"
#include "periscale/core/hdf5_io.h"
#include "periscale/randomfields/rng.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numeric>
#include <sstream>

namespace periscale::peridynamics {

std::vector<double>& property_values(System& s, NodeProperty p) {
  switch (p) {
  case NodeProperty::density:
    return s.density;
  case NodeProperty::bulk_modulus:
    return s.bulk_modulus;
  case NodeProperty::yield_strength:
    return s.yield_strength;
  case NodeProperty::shear_modulus:
    return s.shear_modulus;
  case NodeProperty::critical_stretch:
    break;
  }
  return s.critical_stretch;
}

const std::vector<double>& property_values(const System& s, NodeProperty p) {
  return property_values(const_cast<System&>(s), p);
}

PropertyRange property_range(NodeProperty p) {
  switch (p) {
  case NodeProperty::density:
    return {1e-3, 1e5, 1., 1e5, "kg/m^3"};
  case NodeProperty::bulk_modulus:
  case NodeProperty::shear_modulus:
    return {1e-6, 1e15, 1e3, 1e15, "Pa"};
  case NodeProperty::yield_strength:
    return {1e-6, 1e13, 1e3, 1e13, "Pa"};
  case NodeProperty::critical_stretch:
    break;
  }
  return {1e-12, 10., 1e-9, 10., "-"};
}

namespace {

std::vector<double> read_field(const PropertyFieldSpec& f, std::uint64_t r = 0) {
  return h5::File::open_read(f.file_of(r)).read_doubles(f.hdf5_dataset);
}

// A property array must have the body lattice's shape (nx, ny, nz), C order (z fastest), or
// (1, nx, ny, nz) as random_fields writes one realization: a value count alone would accept a
// transposed or flat array and scramble it. Values must be finite and positive (every node
// property is a density, modulus, strength or stretch).
std::vector<double> read_checked_field(const PropertyFieldSpec& f, std::uint64_t r,
                                       const randomfields::Lattice& lat, const std::string& pre) {
  std::vector<std::uint64_t> shape;
  const std::string file = f.file_of(r);
  auto v = h5::File::open_read(file).read_doubles(f.hdf5_dataset, &shape);
  std::vector<std::uint64_t> want{lat.n[0], lat.n[1], lat.n[2]};
  auto show = [](const std::vector<std::uint64_t>& s) {
    std::string o = "(";
    for (std::size_t k = 0; k < s.size(); ++k) o += (k ? ", " : "") + std::to_string(s[k]);
    return o + ")";
  };
  std::vector<std::uint64_t> got = shape;
  if (got.size() == 4 && got[0] == 1) got.erase(got.begin());
  if (got != want)
    throw InvalidParameter(
        pre + "/hdf5_dataset", file + ":" + f.hdf5_dataset + " of shape " + show(shape),
        "shape " + show(want) + " = (nx, ny, nz) of the body lattice " + lat.describe() +
            ", C order (z fastest), or " + show({1, want[0], want[1], want[2]}));
  // every node in the property's range, named by its lattice index (test
  // Heterogeneity.FieldValuesOutsideThePropertyRangeAreRefused)
  const PropertyRange range = property_range(f.property);
  auto bounds = [&](double lo, double hi) {
    return "[" + format_double(lo) + ", " + format_double(hi) + "] " + range.unit;
  };
  double sum = 0.;
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i]) || !(v[i] >= range.node_lo) || !(v[i] <= range.node_hi)) {
      const std::size_t iz = i % lat.n[2], iy = i / lat.n[2] % lat.n[1],
                        ix = i / (lat.n[1] * lat.n[2]);
      throw InvalidParameter(pre + "/hdf5_dataset", file + ":" + f.hdf5_dataset,
                             "every node's " + to_string(f.property) + " finite and in " +
                                 bounds(range.node_lo, range.node_hi),
                             "node (" + std::to_string(ix) + ", " + std::to_string(iy) + ", " +
                                 std::to_string(iz) + ") = flat index " + std::to_string(i) +
                                 " holds " + format_double(v[i]));
    }
    sum += v[i];
  }
  const double mean = v.empty() ? 0. : sum / double(v.size());
  if (!(mean >= range.mean_lo) || !(mean <= range.mean_hi))
    throw InvalidParameter(pre + "/hdf5_dataset", file + ":" + f.hdf5_dataset,
                           "a field whose mean " + to_string(f.property) + " lies in " +
                               bounds(range.mean_lo, range.mean_hi) + " (a solid's)",
                           "its mean is " + format_double(mean));
  return v;
}
} // namespace

std::string PropertyFieldSpec::file_of(std::uint64_t r) const {
  std::string f = hdf5_file;
  const auto at = f.find("{r}");
  if (at == std::string::npos) return f;
  char buf[32];
  std::snprintf(buf, sizeof buf, "r%05llu", static_cast<unsigned long long>(r));
  return f.replace(at, 3, buf);
}

double PropertyFieldSpec::mean(std::size_t realizations) const {
  if (!hdf5_file.empty()) {
    // the files have one value per node each: the mean of the per-file means is the mean of all
    const std::size_t files = per_realization_file() ? std::max<std::size_t>(1, realizations) : 1;
    double sum = 0.;
    for (std::size_t r = 0; r < files; ++r) {
      const auto v = read_field(*this, r);
      sum += std::accumulate(v.begin(), v.end(), 0.) / double(std::max<std::size_t>(1, v.size()));
    }
    return sum / double(files);
  }
  return marginal.distribution_mean();
}

void PropertyFieldSpec::validate(const std::string& prefix) const {
  require_in_range(prefix + "/marginal/fluctuation_divisor", fluctuation_divisor, 1., INFINITY);
  if (!hdf5_file.empty()) return;
  try {
    marginal.validate();
    if (correlated) correlation.validate();
  } catch (const InvalidParameter& e) {
    throw e.renamed(prefix + "/" + e.parameter()); // marginal/sd -> <prefix>/marginal/sd
  }
  // Gaussian marginals reach zero and below; a property must stay positive (the solver checks
  // every node), so refuse a distribution whose mean is within 5 SD of zero.
  if (marginal.kind == randomfields::MarginalKind::gaussian &&
      marginal.mean - 5. * marginal.sd / fluctuation_divisor <= 0.)
    throw InvalidParameter(prefix + "/marginal/sd", std::to_string(marginal.sd),
                           "< mean/5 (a Gaussian property must stay positive)");
}

std::array<double, 3> JointSpec::normal() const {
  const double a = angle_deg * M_PI / 180.;
  return {std::cos(a), std::sin(a), 0.};
}

bool Heterogeneity::random() const {
  if (node_perturbation > 0.) return true;
  for (const auto& f : fields)
    if (f.hdf5_file.empty() ? f.marginal.distribution_sd() > 0. : f.per_realization_file())
      return true;
  return false;
}

Heterogeneity Heterogeneity::naive_average(std::size_t realizations) const {
  Heterogeneity n;
  n.joint = joint;
  for (const auto& f : fields) {
    PropertyFieldSpec c;
    c.property = f.property;
    c.marginal = randomfields::Marginal::gaussian(f.mean(realizations), 0.); // SD 0: constant
    n.fields.push_back(c);
  }
  return n;
}

std::string Heterogeneity::describe() const {
  std::ostringstream o;
  if (node_perturbation > 0)
    o << "node locations perturbed by U(-a, a)^3, a = " << node_perturbation << " h; ";
  for (const auto& f : fields) {
    o << to_string(f.property) << " ";
    if (!f.hdf5_file.empty())
      // the file name without its folder: a description (and the study signatures built from
      // it) must not change when the same output folder is spelled out vs ./out
      o << "from " << std::filesystem::path(f.hdf5_file).filename().string() << ":"
        << f.hdf5_dataset;
    else {
      o << f.marginal.describe();
      o << (f.correlated ? ", correlated: " + f.correlation.describe() : ", uncorrelated");
      if (f.fluctuation_divisor != 1.) o << ", fluctuation / " << f.fluctuation_divisor;
    }
    o << "; ";
  }
  if (joint.enabled)
    o << "joint at " << joint.angle_deg << " deg, thickness " << joint.thickness * 1e3 << " mm; ";
  std::string s = o.str();
  return s.empty() ? "homogeneous" : s.substr(0, s.size() - 2);
}

HeterogeneitySampler::HeterogeneitySampler(Heterogeneity h, const BodyLattice& body, double spacing)
    : h_(std::move(h)),
      lattice_(randomfields::Lattice::make(3, body.n, {spacing, spacing, spacing})) {
  require_in_range("heterogeneity/node_perturbation", h_.node_perturbation, 0., 0.5);
  for (std::size_t f = 0; f < h_.fields.size(); ++f) {
    const auto& spec = h_.fields[f];
    const std::string section =
        spec.parameter_section.empty() ? "field_" + std::to_string(f) : spec.parameter_section;
    spec.validate(section);
    generators_.emplace_back();
    file_values_.emplace_back();
    if (!spec.hdf5_file.empty()) {
      // realization 0 now: a wrong file stops the run before any work
      file_values_[f] = read_checked_field(spec, 0, lattice_, section);
    } else if (spec.correlated && spec.marginal.distribution_sd() > 0.) {
      randomfields::EmbeddingOptions eo;
      eo.allow_approximation = true; // tau is reported by info(); small lattices embed exactly
      generators_[f] =
          std::make_unique<randomfields::GaussianFieldGenerator>(spec.correlation, lattice_, eo);
    }
  }
}

HeterogeneitySampler::~HeterogeneitySampler() = default;

std::vector<double> HeterogeneitySampler::field_values(std::size_t f, std::uint64_t seed,
                                                       std::uint64_t r) const {
  const auto& spec = h_.fields.at(f);
  if (!spec.hdf5_file.empty()) {
    if (!spec.per_realization_file() || r == 0) return file_values_[f];
    return read_checked_field(spec, r, lattice_,
                              spec.parameter_section.empty() ? "field_" + std::to_string(f)
                                                             : spec.parameter_section);
  }
  // One stream per (seed, realization, property): independent of how realizations are spread,
  // the properties of one realization independent of each other, and the same property drawn
  // alike in every case of a study (common random numbers across cases, deliberately: case
  // differences are then not blurred by sampling noise). A second field of the same property
  // gets its own stream.
  std::uint64_t occurrence = 0;
  for (std::size_t g = 0; g < f; ++g) occurrence += h_.fields[g].property == spec.property;
  const std::uint64_t key = randomfields::stream_key(
      seed, 0x50524f50ull /*PROP*/, r, std::uint64_t(spec.property) * 1024u + occurrence);
  std::vector<double> v;
  if (spec.marginal.distribution_sd() == 0.)
    v.assign(lattice_.size(), spec.marginal.distribution_mean());
  else {
    v = generators_[f] ? generators_[f]->realization(key, 0)
                       : randomfields::white_noise(lattice_, key, 0);
    spec.marginal.apply(v);
  }
  if (spec.fluctuation_divisor != 1.)
    randomfields::scale_fluctuation(v, spec.marginal.distribution_mean(), spec.fluctuation_divisor);
  return v;
}

void apply_label_materials(System& sys, std::size_t body, const Shape& labels,
                           const std::vector<std::pair<std::int32_t, Material>>& materials,
                           const std::string& where) {
  const BodyLattice& b = sys.bodies().at(body);
  for (const auto& [label, m] : materials)
    if (m.compressive_yield_ratio != b.material.compressive_yield_ratio)
      throw InvalidParameter(where, std::to_string(label) + ": " + m.name,
                             "materials with the body's compressive_yield_ratio (" +
                                 format_double(b.material.compressive_yield_ratio) + ")");
  for (std::size_t q = 0; q < b.size(); ++q) {
    const std::size_t i = b.first + q;
    const std::int64_t l = voxel_label(labels, sys.lattice().lattice_position(i));
    for (const auto& [label, m] : materials)
      if (l == label) {
        sys.density[i] = m.density;
        sys.bulk_modulus[i] = m.bulk_modulus;
        sys.shear_modulus[i] = m.shear_modulus;
        sys.yield_strength[i] = m.yield_strength;
        sys.critical_stretch[i] = m.critical_stretch;
      }
  }
}

AppliedHeterogeneity HeterogeneitySampler::apply(System& sys, std::size_t body, std::uint64_t seed,
                                                 std::uint64_t r) const {
  const BodyLattice& b = sys.bodies().at(body);
  if (b.size() != lattice_.size())
    throw std::logic_error("HeterogeneitySampler::apply: body lattice differs from the sampler's");
  AppliedHeterogeneity out;
  if (h_.node_perturbation > 0.)
    sys.perturb_reference_positions(
        h_.node_perturbation, randomfields::stream_key(seed, 0x4e4f4445ull /*NODE*/, r), int(body));
  for (std::size_t f = 0; f < h_.fields.size(); ++f) {
    const auto v = field_values(f, seed, r);
    auto& dst = property_values(sys, h_.fields[f].property);
    std::copy(v.begin(), v.end(), dst.begin() + std::ptrdiff_t(b.first));
    // A random bulk modulus carries the shear modulus with it at the body's Poisson ratio
    // (G_i = G K_i / K): the state-based model then sees one random stiffness, as the paper's
    // bond-based cases do. A shear-modulus field listed after it replaces that (the pipeline's
    // G^d, G^t). (G is unused by bond-based models.)
    if (h_.fields[f].property == NodeProperty::bulk_modulus)
      for (std::size_t q = 0; q < v.size(); ++q)
        sys.shear_modulus[b.first + q] =
            b.material.shear_modulus * (v[q] / b.material.bulk_modulus);
    FieldSummary s;
    s.property = h_.fields[f].property;
    const double n = double(v.size());
    s.mean = std::accumulate(v.begin(), v.end(), 0.) / n;
    double ss = 0.;
    for (double x : v) ss += (x - s.mean) * (x - s.mean);
    s.sd = v.size() > 1 ? std::sqrt(ss / (n - 1.)) : 0.;
    const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
    s.min = *lo;
    s.max = *hi;
    out.fields.push_back(s);
  }
  if (h_.joint.enabled) {
    const auto& c = h_.joint.centre_fraction;
    const double h = sys.options().spacing;
    std::array<double, 3> p{};
    for (int a = 0; a < 3; ++a) p[a] = b.origin[a] - 0.5 * h + c[a] * double(b.n[a]) * h;
    out.joint_half_bonds_broken = sys.break_bonds_through_slab(
        p, h_.joint.normal(), h_.joint.thickness, int(body),
        h_.joint.thickness == 0. && h_.joint.closed ? bond_cut : bond_broken);
  }
  return out;
}

} // namespace periscale::peridynamics
