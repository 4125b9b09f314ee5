// Workflow uncorrelated_heterogeneity (paper Sec. 6.1, Tables 2-3, Figs. 11-13): the granite
// column with perturbed node locations, Weibull bulk modulus, Weibull critical stretch, both,
// and oblique joints, at 100 and 4000 m/s; Monte Carlo ensembles (Strategy 1) against naive
// averaging (Strategy 2), beside the paper's tables.
#include "periscale/core/errors.h"
#include "periscale/workflows/app.h"
#include "periscale/workflows/study.h"

#include <sstream>

using namespace periscale;
using namespace periscale::peridynamics;
using namespace periscale::workflows;
namespace P = dealii::Patterns;

namespace {

std::string num(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

void declare(dealii::ParameterHandler& prm) {
  prm.enter_subsection("heterogeneity");
  prm.declare_entry("node_perturbation", "0.2", P::Double(0., 0.5),
                    "Case node_locations_perturbed: every column node moves by U(-a, a) per axis, "
                    "a = this fraction of the spacing (the paper gives no amplitude; 0.2 is our "
                    "choice). Bonds keep their lattice family; reference lengths follow the "
                    "moved nodes.");
  prm.declare_entry("weibull_shapes", "0.5, 50", P::List(P::Double(0.), 1),
                    "Weibull shapes m of the weibull_K and weibull_s0 cases (paper 0.5 and 50); "
                    "scale K0 = mean / Gamma(1 + 1/m) so that the mean equals the homogeneous "
                    "value. Values independent per node.");
  prm.declare_entry("combined_shape", "0.5", P::Double(0.),
                    "Weibull shape m of both K and s0 in the weibull_K_and_s0 case (paper 0.5).");
  prm.leave_subsection();
  prm.enter_subsection("joint");
  prm.declare_entry("thicknesses", "0, 1.53e-3", P::List(P::Double(0.), 0),
                    "Joint cases: thickness [m] of a planar joint through the column centre "
                    "(paper 0 and 1.53 mm). 0: bonds crossing the plane start broken; > 0: "
                    "every bond touching or crossing the slab starts broken (nodes inside are "
                    "100 % damaged but keep mass and contact).");
  prm.declare_entry("closed_crack", "true", P::Bool(),
                    "Thickness 0: the cut faces form a closed crack, the cut bonds still carry "
                    "compression through the bond law (no tension, no failure), the standard "
                    "reading of a pre-existing crack under compression. false: open faces, "
                    "compression crosses only by contact, which engages after 10 % compressive "
                    "strain (0.9 of the lattice distance). Thicker joints are always open: their "
                    "slab of fully broken nodes carries load by contact.");
  prm.declare_entry("angle_deg", "45", P::Double(0., 90.),
                    "Angle between the joint's normal and the impact direction x [deg] (normal "
                    "in the x-y plane; paper 45).");
  prm.leave_subsection();
  declare_custom_field(prm);
}

std::vector<StudyCase> cases(dealii::ParameterHandler& prm, const ImpactSetup& base) {
  const Material& g = base.problem.bodies.at(base.problem.target_body).material;
  prm.enter_subsection("heterogeneity");
  const double a = prm.get_double("node_perturbation");
  const auto shapes = parse_double_list(prm.get("weibull_shapes"));
  const double mboth = prm.get_double("combined_shape");
  prm.leave_subsection();
  prm.enter_subsection("joint");
  const auto thick = parse_double_list(prm.get("thicknesses"));
  const double angle = prm.get_double("angle_deg");
  const bool closed = prm.get_bool("closed_crack");
  prm.leave_subsection();
  for (double m : shapes) require_in_range("heterogeneity/weibull_shapes", m, 0., 1e3, true);
  require_distinct("heterogeneity/weibull_shapes", shapes);
  require_distinct("joint/thicknesses", thick);
  {
    // a joint is a slab inside the column: at most half its length along x
    const auto& col = base.problem.bodies.at(base.problem.target_body);
    for (double t : thick) require_in_range("joint/thicknesses", t, 0., 0.5 * col.size[0]);
  }
  require_in_range("heterogeneity/combined_shape", mboth, 0., 1e3, true);

  auto weibull = [](NodeProperty p, double m, double mean) {
    PropertyFieldSpec f;
    f.property = p;
    f.marginal = randomfields::Marginal::weibull_with_mean(m, mean);
    f.correlated = false;
    return f;
  };
  std::vector<StudyCase> out;
  out.push_back({"homogeneous", "Homogeneous", {}, std::nullopt, "homogeneous", "", "", "", {}});
  StudyCase pert{"node_locations_perturbed",
                 "Node locations perturbed",
                 {},
                 std::nullopt,
                 "node_locations_perturbed",
                 "",
                 "",
                 "",
                 {}};
  pert.heterogeneity.node_perturbation = a;
  out.push_back(pert);
  for (double m : shapes) {
    StudyCase c{"weibull_K_m" + num(m),
                "Weibull K, m = " + num(m),
                {},
                std::nullopt,
                "weibull_K",
                num(m),
                "",
                "",
                {}};
    c.heterogeneity.fields.push_back(weibull(NodeProperty::bulk_modulus, m, g.bulk_modulus));
    out.push_back(c);
  }
  for (double m : shapes) {
    StudyCase c{"weibull_s0_m" + num(m),
                "Weibull s0, m = " + num(m),
                {},
                std::nullopt,
                "weibull_s0",
                "",
                num(m),
                "",
                {}};
    c.heterogeneity.fields.push_back(
        weibull(NodeProperty::critical_stretch, m, g.critical_stretch));
    out.push_back(c);
  }
  {
    StudyCase c{"weibull_K_and_s0_m" + num(mboth),
                "Weibull K and s0, m = " + num(mboth),
                {},
                std::nullopt,
                "weibull_K_and_s0",
                num(mboth),
                num(mboth),
                "",
                {}};
    c.heterogeneity.fields.push_back(weibull(NodeProperty::bulk_modulus, mboth, g.bulk_modulus));
    c.heterogeneity.fields.push_back(
        weibull(NodeProperty::critical_stretch, mboth, g.critical_stretch));
    out.push_back(c);
  }
  for (double t : thick) {
    const std::string mm = num(t * 1e3) + "mm";
    StudyCase c{"joint_oblique_" + mm,
                "Joint (oblique), " + num(t * 1e3) + " mm",
                {},
                std::nullopt,
                "joint_oblique_" + mm,
                "",
                "",
                "",
                {}};
    c.heterogeneity.joint.enabled = true;
    c.heterogeneity.joint.thickness = t;
    c.heterogeneity.joint.angle_deg = angle;
    c.heterogeneity.joint.closed = closed;
    out.push_back(c);
  }
  for (auto& c : parse_custom_field(prm)) out.push_back(c);
  return out;
}

} // namespace

int main(int argc, char** argv) {
  StudyDefinition def;
  def.name = "uncorrelated_heterogeneity";
  def.description = "uncorrelated heterogeneity and joints, ensembles vs naive averaging "
                    "(paper Sec. 6.1, Tables 2-3, Figs. 11-13)";
  def.paper_tables = {2, 3};
  def.toughness_cases = {"node_locations_perturbed", "weibull_K_m0.5"};
  def.declare = declare;
  def.cases = cases;
  return run_study(argc, argv, def);
}
