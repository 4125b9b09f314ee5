#pragma once
// Parameter sections for random fields, shared by every workflow that draws them
// (declare/parse pairs in the style of deal.II step-44). Entry names equal the names the
// randomfields library uses in its errors, so an error points at the file line that set it.
#include "periscale/randomfields/circulant_embedding.h"
#include "periscale/randomfields/correlation.h"
#include "periscale/randomfields/lattice.h"
#include "periscale/randomfields/marginal.h"

#include <deal.II/base/parameter_handler.h>

#include <cstdint>
#include <string>
#include <vector>

namespace periscale::workflows {

struct LatticeParameters {
  randomfields::Lattice lattice;
  static void declare(dealii::ParameterHandler& prm, int dim = 2, std::size_t n = 1000,
                      double spacing = 1e-3);
  void parse(dealii::ParameterHandler& prm);
};

// `section`: the subsection path the parse runs in ("custom_field/"), prefixed to the names in
// its errors so that they name the entry the user set.
// The correlation model; `alpha` may list several exponents (one case each), as in Fig. 3.
struct CorrelationParameters {
  std::vector<randomfields::CorrelationModel> cases;
  std::vector<std::string> labels;
  static void declare(dealii::ParameterHandler& prm, const std::string& default_alpha = "1, 2",
                      double default_lc = 0.02);
  void parse(dealii::ParameterHandler& prm, const std::string& section = "");

private:
  void parse_here(dealii::ParameterHandler& prm);
};

struct MarginalParameters {
  randomfields::Marginal marginal;
  bool correlated = true;          // false: white noise with the same marginal
  double fluctuation_divisor = 1.; // the paper's "RVs/1000" case: 1000
  static void declare(dealii::ParameterHandler& prm);
  void parse(dealii::ParameterHandler& prm, const std::string& section = "");
  // Transforms standard-normal values in place (marginal, then fluctuation scaling).
  void apply(std::vector<double>& values) const;

private:
  void parse_here(dealii::ParameterHandler& prm);
};

struct EmbeddingParameters {
  randomfields::EmbeddingOptions options;
  static void declare(dealii::ParameterHandler& prm);
  void parse(dealii::ParameterHandler& prm);
};

struct EnsembleParameters {
  std::size_t n_realizations = 2;
  std::uint64_t seed = 20161;
  std::uint64_t first_realization = 0;
  static void declare(dealii::ParameterHandler& prm, std::size_t default_n = 2);
  void parse(dealii::ParameterHandler& prm);
};

} // namespace periscale::workflows
