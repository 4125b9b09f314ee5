#include "periscale/workflows/random_field_parameters.h"

#include "periscale/core/errors.h"
#include "periscale/workflows/app.h"

#include <sstream>

namespace periscale::workflows {

using dealii::ParameterHandler;
namespace P = dealii::Patterns;

void LatticeParameters::declare(ParameterHandler& prm, int dim, std::size_t n, double spacing) {
  prm.enter_subsection("lattice");
  prm.declare_entry("dim", std::to_string(dim), P::Integer(1, 3), "Number of lattice axes.");
  prm.declare_entry("nx", std::to_string(n), P::Integer(1), "Lattice points along x.");
  prm.declare_entry("ny", std::to_string(dim >= 2 ? n : 1), P::Integer(1),
                    "Lattice points along y (must be 1 if dim < 2).");
  prm.declare_entry("nz", std::to_string(dim >= 3 ? n : 1), P::Integer(1),
                    "Lattice points along z (must be 1 if dim < 3).");
  std::ostringstream s;
  s << spacing;
  prm.declare_entry("spacing", s.str(), P::Double(0.), "Lattice spacing [m] (all axes).");
  prm.leave_subsection();
}

void LatticeParameters::parse(ParameterHandler& prm) {
  prm.enter_subsection("lattice");
  const int dim = prm.get_integer("dim");
  std::array<std::size_t, 3> n{static_cast<std::size_t>(prm.get_integer("nx")),
                               static_cast<std::size_t>(prm.get_integer("ny")),
                               static_cast<std::size_t>(prm.get_integer("nz"))};
  const double h = prm.get_double("spacing");
  prm.leave_subsection();
  lattice.dim = dim;
  lattice.n = n;
  lattice.spacing = {h, h, h};
  lattice.validate();
}

void CorrelationParameters::declare(ParameterHandler& prm, const std::string& default_alpha,
                                    double default_lc) {
  prm.enter_subsection("correlation");
  prm.declare_entry("model", "stable",
                    P::Selection(randomfields::correlation_family_names.allowed()),
                    "Correlation model rho(r): stable = powered exponential exp(-A r^alpha), "
                    "eq. (3); exponential; gaussian; matern (nu); generalized_cauchy "
                    "(1+(r/l)^alpha)^(-beta/alpha).");
  prm.declare_entry("alpha", default_alpha, P::List(P::Double(0., 2.), 1),
                    "Exponent(s) alpha in (0, 2] of the stable / generalized Cauchy model. A "
                    "list gives one case per value (e.g. Fig. 3's contrasting pair); ignored "
                    "(first value used) by other models.");
  prm.declare_entry("length_given_by", "correlation_length",
                    P::Selection("correlation_length|A|scale_length"),
                    "Which of the three length parameters defines the model; the others are "
                    "derived.");
  std::ostringstream s;
  s << default_lc;
  prm.declare_entry("correlation_length", s.str(), P::Double(0.),
                    "Correlation length l_c = int_0^inf rho(r) dr [m], eq. (4).");
  prm.declare_entry("A", "1", P::Double(0.),
                    "Stable model's A [m^-alpha] in exp(-A r^alpha) (stable model only).");
  prm.declare_entry("scale_length", "0.01", P::Double(0.),
                    "Scale length l [m] with rho(r) = f(r / l).");
  prm.declare_entry("beta", "2", P::Double(0.),
                    "Generalized Cauchy tail exponent beta > 0 (l_c finite only for beta > 1).");
  prm.declare_entry("nu", "1.5", P::Double(0., 100.), "Matern smoothness nu > 0.");
  prm.leave_subsection();
}

namespace {
// Runs a parse that names parameters relative to its subsection; its errors get `section`
// prefixed, so they name the entry the user set.
template <class F> void in_section(const std::string& section, F&& parse) {
  try {
    parse();
  } catch (const InvalidParameter& e) {
    throw e.renamed(section + e.parameter());
  }
}
} // namespace

void CorrelationParameters::parse(ParameterHandler& prm, const std::string& section) {
  in_section(section, [&] { parse_here(prm); });
}

void CorrelationParameters::parse_here(ParameterHandler& prm) {
  using namespace randomfields;
  prm.enter_subsection("correlation");
  const CorrelationFamily family = correlation_family_from_string(prm.get("model"));
  std::vector<double> alphas = parse_double_list(prm.get("alpha"));
  const std::string by = prm.get("length_given_by");
  const double lc = prm.get_double("correlation_length"), A = prm.get_double("A"),
               l = prm.get_double("scale_length"), beta = prm.get_double("beta"),
               nu = prm.get_double("nu");
  prm.leave_subsection();
  const bool uses_alpha =
      family == CorrelationFamily::stable || family == CorrelationFamily::generalized_cauchy;
  if (!uses_alpha) alphas.resize(1);
  cases.clear();
  labels.clear();
  for (double alpha : alphas) {
    CorrelationModel shape;
    shape.family = family;
    shape.alpha = alpha;
    shape.beta = beta;
    shape.nu = nu;
    CorrelationModel m;
    if (by == "A") {
      if (family != CorrelationFamily::stable)
        throw InvalidParameter("correlation/length_given_by", by,
                               "correlation_length|scale_length for model " + to_string(family));
      m = CorrelationModel::stable_from_A(A, alpha);
    } else if (by == "scale_length") {
      m = CorrelationModel::with_scale_length(shape, l);
    } else {
      m = CorrelationModel::with_correlation_length(shape, lc);
    }
    m.validate();
    cases.push_back(m);
    std::ostringstream os;
    os << to_string(family);
    if (uses_alpha) os << "_alpha" << alpha;
    labels.push_back(os.str());
  }
}

void MarginalParameters::declare(ParameterHandler& prm) {
  prm.enter_subsection("marginal");
  prm.declare_entry("distribution", "gaussian",
                    P::Selection(randomfields::marginal_kind_names.allowed()),
                    "One-point distribution of the field (translation field F^-1(Phi(Z))).");
  prm.declare_entry("mean", "0", P::Double(),
                    "Mean (gaussian, lognormal; weibull if "
                    "weibull_scale_from_mean) [unit of the property].");
  prm.declare_entry("sd", "1", P::Double(0.), "Standard deviation (gaussian, lognormal), >= 0.");
  prm.declare_entry("weibull_shape", "1", P::Double(0.), "Weibull shape m > 0.");
  prm.declare_entry("weibull_scale", "1", P::Double(0.), "Weibull scale K0 > 0.");
  prm.declare_entry("weibull_scale_from_mean", "false", P::Bool(),
                    "If true, K0 = mean / Gamma(1 + 1/m) so the Weibull mean equals 'mean'.");
  prm.declare_entry("lower", "0", P::Double(), "Uniform lower bound.");
  prm.declare_entry("upper", "1", P::Double(), "Uniform upper bound (> lower).");
  prm.declare_entry("correlated", "true", P::Bool(),
                    "false: uncorrelated (white-noise) field with the same marginal.");
  prm.declare_entry("fluctuation_divisor", "1", P::Double(0., 1e12),
                    "Divide the fluctuation about the mean by this factor (> 0), keeping the "
                    "mean: the paper's 'RVs/1000' case is 1000.");
  prm.leave_subsection();
}

void MarginalParameters::parse(ParameterHandler& prm, const std::string& section) {
  in_section(section, [&] { parse_here(prm); });
}

void MarginalParameters::parse_here(ParameterHandler& prm) {
  using namespace randomfields;
  prm.enter_subsection("marginal");
  const MarginalKind kind = marginal_kind_from_string(prm.get("distribution"));
  const double mean = prm.get_double("mean"), sd = prm.get_double("sd"),
               m = prm.get_double("weibull_shape"), K0 = prm.get_double("weibull_scale"),
               lo = prm.get_double("lower"), hi = prm.get_double("upper");
  const bool from_mean = prm.get_bool("weibull_scale_from_mean");
  correlated = prm.get_bool("correlated");
  fluctuation_divisor = prm.get_double("fluctuation_divisor");
  prm.leave_subsection();
  // above 1e12 the scaled fluctuation falls below double precision relative to the mean (or
  // underflows about a zero mean): the "random" field is a constant in all but name
  require_in_range("marginal/fluctuation_divisor", fluctuation_divisor, 0., 1e12, true, false);
  switch (kind) {
  case MarginalKind::gaussian:
    marginal = Marginal::gaussian(mean, sd);
    break;
  case MarginalKind::weibull:
    marginal = from_mean ? Marginal::weibull_with_mean(m, mean) : Marginal::weibull(m, K0);
    break;
  case MarginalKind::lognormal:
    marginal = Marginal::lognormal(mean, sd);
    break;
  case MarginalKind::uniform:
    marginal = Marginal::uniform(lo, hi);
    break;
  }
}

void MarginalParameters::apply(std::vector<double>& v) const {
  marginal.apply(v);
  if (fluctuation_divisor != 1.)
    randomfields::scale_fluctuation(v, marginal.distribution_mean(), fluctuation_divisor);
}

void EmbeddingParameters::declare(ParameterHandler& prm) {
  prm.enter_subsection("embedding");
  prm.declare_entry("max_bytes", "4e9", P::Double(1e3),
                    "Memory cap [bytes] for the circulant embedding (eigenvalues + work array).");
  prm.declare_entry("max_padding_factor", "4", P::Double(1., 64.),
                    "Largest embedding size per axis, as a multiple of the minimal 2(n-1).");
  prm.declare_entry("initial_padding_factor", "1", P::Double(1., 64.),
                    "Start from this multiple of the minimal embedding size.");
  prm.declare_entry("allow_approximation", "false", P::Bool(),
                    "At the cap, clip negative eigenvalues (reports tau) instead of failing.");
  prm.declare_entry("negative_eigenvalue_tolerance", "1e-10", P::Double(0., 1e-2),
                    "Negative eigenvalues above -tol * max are round-off and set to zero.");
  prm.leave_subsection();
}

void EmbeddingParameters::parse(ParameterHandler& prm) {
  prm.enter_subsection("embedding");
  options.max_bytes = prm.get_double("max_bytes");
  options.max_padding_factor = prm.get_double("max_padding_factor");
  options.initial_padding_factor = prm.get_double("initial_padding_factor");
  options.allow_approximation = prm.get_bool("allow_approximation");
  options.negative_eigenvalue_tolerance = prm.get_double("negative_eigenvalue_tolerance");
  prm.leave_subsection();
}

void EnsembleParameters::declare(ParameterHandler& prm, std::size_t default_n) {
  prm.enter_subsection("ensemble");
  prm.declare_entry("n_realizations", std::to_string(default_n), P::Integer(1),
                    "Number of realizations.");
  prm.declare_entry("seed", "20161", P::Integer(0),
                    "Seed; realization k is reproducible on its own from (seed, k).");
  prm.declare_entry("first_realization", "0", P::Integer(0),
                    "Index of the first realization (to extend an ensemble).");
  prm.leave_subsection();
}

void EnsembleParameters::parse(ParameterHandler& prm) {
  prm.enter_subsection("ensemble");
  n_realizations = prm.get_integer("n_realizations");
  seed = static_cast<std::uint64_t>(prm.get_integer("seed"));
  first_realization = prm.get_integer("first_realization");
  prm.leave_subsection();
}

} // namespace periscale::workflows
