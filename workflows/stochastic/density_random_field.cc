// Workflow density_random_field (paper Sec. 6.2, Tables 4-5, Figs. 14-16): the granite column's
// density as a spatially correlated Gaussian random field (powered-exponential correlation),
// the same field with its fluctuation divided by 1000, and uncorrelated Gaussian values with
// the same mean and SD, at 100 and 4000 m/s; ensembles against naive averaging.
#include "periscale/core/errors.h"
#include "periscale/workflows/app.h"
#include "periscale/workflows/random_field_parameters.h"
#include "periscale/workflows/study.h"

using namespace periscale;
using namespace periscale::peridynamics;
using namespace periscale::workflows;
namespace P = dealii::Patterns;

namespace {

void declare(dealii::ParameterHandler& prm) {
  prm.enter_subsection("density");
  prm.declare_entry("mean", "2627", P::Double(0.), "Mean density [kg/m^3] (paper 2627).");
  prm.declare_entry("sd", "262.7", P::Double(0.), "Standard deviation [kg/m^3] (paper 262.7).");
  prm.declare_entry("fluctuation_divisor", "1000", P::Double(1.),
                    "The 'RV/1000' case: the correlated field's fluctuation about the mean is "
                    "divided by this (paper 1000).");
  // The paper does not state its correlation length; 4 mm (a fifth of the column's
  // cross-section, 4 cells at 1 mm) is our documented choice.
  CorrelationParameters::declare(prm, "1", 4e-3);
  prm.leave_subsection();
  declare_custom_field(prm);
}

std::vector<StudyCase> cases(dealii::ParameterHandler& prm, const ImpactSetup&) {
  prm.enter_subsection("density");
  const double mean = prm.get_double("mean"), sd = prm.get_double("sd");
  const double divisor = prm.get_double("fluctuation_divisor");
  CorrelationParameters cp;
  cp.parse(prm, "density/");
  prm.leave_subsection();
  require_in_range("density/mean", mean, 0., 1e5, true);
  // the solver needs positive densities: refuse a Gaussian within 5 SD of zero (named here, as
  // density/sd; the library would call it field_0/marginal/sd)
  if (mean - 5. * sd <= 0.)
    throw InvalidParameter("density/sd", format_double(sd),
                           "< density/mean / 5 (a Gaussian density must stay positive)");
  if (cp.cases.size() != 1)
    throw InvalidParameter("density/correlation/alpha", std::to_string(cp.cases.size()),
                           "one exponent");
  auto field = [&](bool correlated, double div) {
    PropertyFieldSpec f;
    f.property = NodeProperty::density;
    f.marginal = randomfields::Marginal::gaussian(mean, sd);
    f.correlated = correlated;
    f.correlation = cp.cases[0];
    f.fluctuation_divisor = div;
    return f;
  };
  std::vector<StudyCase> out;
  out.push_back({"homogeneous", "Homogeneous", {}, std::nullopt, "homogeneous", "", "", "", {}});
  StudyCase c1{"density_correlated",
               "Correlated",
               {},
               std::nullopt,
               "density_correlated",
               "",
               "",
               "262.7",
               {}};
  c1.heterogeneity.fields.push_back(field(true, 1.));
  StudyCase c2{"density_correlated_rv_over_1000",
               "Correlated (RV/1000)",
               {},
               std::nullopt,
               "density_correlated_rv_over_1000",
               "",
               "",
               "262.7",
               {}};
  c2.heterogeneity.fields.push_back(field(true, divisor));
  StudyCase c3{"density_uncorrelated",
               "Uncorrelated",
               {},
               std::nullopt,
               "density_uncorrelated",
               "",
               "",
               "262.7",
               {}};
  c3.heterogeneity.fields.push_back(field(false, 1.));
  out.insert(out.end(), {c1, c2, c3});
  for (auto& c : parse_custom_field(prm)) out.push_back(c);
  return out;
}

} // namespace

int main(int argc, char** argv) {
  StudyDefinition def;
  def.name = "density_random_field";
  def.description = "density random fields, ensembles vs naive averaging (paper Sec. 6.2, "
                    "Tables 4-5, Figs. 14-16)";
  def.default_field_fractions = "0.4, 1"; // 100 us of 250 us (Fig. 15); 15 us (Fig. 16)
  def.paper_tables = {4, 5};
  def.declare = declare;
  def.cases = cases;
  return run_study(argc, argv, def);
}
