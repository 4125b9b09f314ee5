#pragma once
// Exact simulation of stationary Gaussian fields on a regular lattice by circulant embedding
// (Dietrich & Newsam 1997; Wood & Chan 1994). The lattice's covariance matrix is embedded in a
// (block-)circulant one on an m0 x m1 x m2 periodic grid with m_i >= 2 (n_i - 1); its eigenvalues
// are the DFT of the embedded covariance, computed here as a separable DCT-I of the even first
// row (FFTW REDFT00, 2^dim times less memory than the full grid). If every eigenvalue is >= 0 the
// fields are exact in distribution; otherwise the padding grows, and at the memory cap the run
// stops or (if approximation is allowed) negative eigenvalues are clipped and the error
// tau = sum|lambda_-| / sum lambda is reported.
//
// One complex FFT of sqrt(lambda/M) (xi_1 + i xi_2) gives two independent realizations (real
// and imaginary parts): realization k is part (k % 2) of pair k / 2. The normals of pair p come
// from streams keyed by (seed, p, row), so realization k is reproducible on its own and does
// not depend on the number of threads.
#include "periscale/randomfields/correlation.h"
#include "periscale/randomfields/lattice.h"

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace periscale::randomfields {

struct EmbeddingOptions {
  // Negative eigenvalues with |lambda| <= this * max(lambda) are round-off, set to zero.
  double negative_eigenvalue_tolerance = 1e-10;
  // Most bytes the embedding may use (eigenvalues + one complex work array per thread).
  double max_bytes = 4.0e9;
  // Largest factor by which the padding may grow beyond the minimal 2(n-1) per axis.
  double max_padding_factor = 4.0;
  // Clip negative eigenvalues at the cap instead of failing (reports tau).
  bool allow_approximation = false;
  // Extra padding, as a factor >= 1 on the minimal embedding size, to start from.
  double initial_padding_factor = 1.0;
};

struct EmbeddingInfo {
  std::array<std::size_t, 3> m{1, 1, 1}; // embedding grid
  int growth_steps = 0;                  // times the padding was grown
  double min_eigenvalue_relative = 0.;   // min(lambda) / max(lambda) before clipping
  double tau = 0.;                       // sum |lambda_-| / sum lambda (0 when exact)
  bool exact = true;                     // all eigenvalues >= -tolerance * max
  double bytes = 0.;                     // eigenvalue table + one work array
  double seconds_setup = 0.;             // eigenvalue computation incl. growth
  std::string describe() const;
};

class GaussianFieldGenerator {
public:
  // Computes the embedding eigenvalues (the expensive, reusable part). Throws InvalidParameter
  // for an invalid model/lattice, or std::runtime_error (naming 'embedding/max_bytes') when no
  // nonnegative embedding fits under the cap and approximation is not allowed.
  GaussianFieldGenerator(const CorrelationModel& model, const Lattice& lattice,
                         const EmbeddingOptions& options = {});
  ~GaussianFieldGenerator();
  GaussianFieldGenerator(const GaussianFieldGenerator&) = delete;
  GaussianFieldGenerator& operator=(const GaussianFieldGenerator&) = delete;

  const EmbeddingInfo& info() const { return info_; }
  const Lattice& lattice() const { return lattice_; }
  const CorrelationModel& model() const { return model_; }

  // Zero-mean, unit-variance realizations 2p and 2p+1 into out0, out1 (lattice.size() each).
  void realization_pair(std::uint64_t seed, std::uint64_t pair, double* out0, double* out1) const;
  // Realization k alone (computes its pair, returns one part).
  std::vector<double> realization(std::uint64_t seed, std::uint64_t k) const;
  // Realizations first .. first+count-1, pairs spread over OpenMP threads.
  std::vector<std::vector<double>> realizations(std::uint64_t seed, std::uint64_t first,
                                                std::size_t count) const;

private:
  struct Impl;
  CorrelationModel model_;
  Lattice lattice_;
  EmbeddingInfo info_;
  std::unique_ptr<Impl> impl_;
};

// Independent N(0,1) values at every lattice point (white noise), realization k of seed.
std::vector<double> white_noise(const Lattice& lattice, std::uint64_t seed, std::uint64_t k);

// Smallest size >= n whose prime factors are 2, 3, 5, 7 (fast FFTW sizes), and even if asked.
std::size_t fast_fft_size(std::size_t n, bool even);

} // namespace periscale::randomfields
