// Workflow timestep_stability (paper Sec. 6.3, Figs. 17-18): the homogeneous impact with
// several safety factors S on the Silling-Askari stable step, at 100 m/s (to 250 us) and
// 4000 m/s (to 15 us); reports the largest difference of the velocity-magnitude fields between
// safety factors. Every run ends exactly at the end time (the step is shortened to land on it).
#include "periscale/core/errors.h"
#include "periscale/workflows/app.h"
#include "periscale/workflows/study.h"

#include <sstream>

using namespace periscale;
using namespace periscale::workflows;
namespace P = dealii::Patterns;

namespace {

void declare(dealii::ParameterHandler& prm) {
  prm.enter_subsection("timestep");
  prm.declare_entry(
      "safety_factors_low_speed", "0.1, 0.01", P::List(P::Double(0., 1.), 1),
      "Safety factors at impact speeds below 1000 m/s (paper: 0.1, 0.01 at 100 m/s).");
  prm.declare_entry("safety_factors_high_speed", "0.1, 0.01, 0.001", P::List(P::Double(0., 1.), 1),
                    "Safety factors at impact speeds of 1000 m/s and above (paper: 0.1, 0.01, "
                    "0.001 at 4000 m/s).");
  prm.leave_subsection();
}

std::vector<StudyCase> cases(dealii::ParameterHandler& prm, const ImpactSetup&) {
  prm.enter_subsection("timestep");
  const auto low = parse_double_list(prm.get("safety_factors_low_speed"));
  const auto high = parse_double_list(prm.get("safety_factors_high_speed"));
  prm.leave_subsection();
  prm.enter_subsection("study");
  const auto speeds = parse_double_list(prm.get("speeds"));
  prm.leave_subsection();
  require_distinct("timestep/safety_factors_low_speed", low);
  require_distinct("timestep/safety_factors_high_speed", high);
  for (double S : low) require_in_range("timestep/safety_factors_low_speed", S, 0., 1., true);
  for (double S : high) require_in_range("timestep/safety_factors_high_speed", S, 0., 1., true);
  std::vector<double> all = low;
  for (double s : high)
    if (std::find(all.begin(), all.end(), s) == all.end()) all.push_back(s);
  std::vector<StudyCase> out;
  for (double S : all) {
    std::ostringstream n;
    n << S;
    std::string name = "S", label = "S = ";
    name += n.str();
    label += n.str();
    StudyCase c{name, label, {}, S, "", "", "", "", {}};
    for (double v : speeds)
      if (std::find(v < 1000. ? low.begin() : high.begin(), v < 1000. ? low.end() : high.end(),
                    S) != (v < 1000. ? low.end() : high.end()))
        c.speeds.push_back(v);
    if (!c.speeds.empty()) out.push_back(c);
  }
  return out;
}

} // namespace

int main(int argc, char** argv) {
  StudyDefinition def;
  def.name = "timestep_stability";
  def.description = "time-step stability: safety factors of the stable step (paper Sec. 6.3, "
                    "Figs. 17-18)";
  def.default_field_fractions = "1";
  def.compare_cases_fields = true;
  def.naive_by_default = false;
  def.default_realizations = 1;
  def.declare = declare;
  def.cases = cases;
  return run_study(argc, argv, def);
}
