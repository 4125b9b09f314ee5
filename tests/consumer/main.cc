// Uses the installed periscale::peridynamics: a small steel-on-granite impact, which must
// conserve momentum (no external force) — a check that the installed library is the real one.
#include <periscale/peridynamics/impact_run.h>

#include <cmath>
#include <cstdio>

int main() {
  using namespace periscale::peridynamics;
  ImpactProblem p;
  p.bodies = {{"impactor", Material::steel_4340(), {-4e-3, 0, 0}, {4e-3, 6e-3, 6e-3}, {100., 0, 0}},
              {"column", Material::westerly_granite(), {0, 0, 0}, {16e-3, 6e-3, 6e-3}, {0, 0, 0}}};
  p.options.spacing = 1e-3;
  p.end_time = 2e-6;
  const ImpactResult r = run_impact(p);
  std::printf("consumer: %zu nodes, %zu steps, momentum error %.3g\n", r.nodes, r.steps,
              r.momentum_error);
  return r.steps > 0 && std::abs(r.momentum_error) < 1e-10 ? 0 : 1;
}
