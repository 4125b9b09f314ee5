#include "periscale/randomfields/rng.h"

#include <cmath>

namespace periscale::randomfields {

namespace {
constexpr double zig_r = 3.442619855899;      // start of the tail (128 layers)
constexpr double zig_v = 9.91256303526217e-3; // area of each layer
} // namespace

StandardNormal::StandardNormal() {
  double f = std::exp(-0.5 * zig_r * zig_r);
  x_[0] = zig_v / f; // base layer includes the tail
  x_[1] = zig_r;
  x_[layers] = 0.;
  for (int i = 2; i < layers; ++i) {
    x_[i] = std::sqrt(-2. * std::log(zig_v / x_[i - 1] + f));
    f = std::exp(-0.5 * x_[i] * x_[i]);
  }
  for (int i = 0; i < layers; ++i) ratio_[i] = x_[i + 1] / x_[i];
}

const StandardNormal& StandardNormal::instance() {
  static const StandardNormal s;
  return s;
}

double StandardNormal::slow_path(Xoshiro256pp& g, double u, int i) const {
  for (bool first = true;; first = false) {
    if (!first) {
      const std::uint64_t bits = g();
      u = 2. * ((static_cast<double>(bits >> 11) + 0.5) * 0x1.0p-53) - 1.;
      i = static_cast<int>(bits & 0x7F);
      if (std::abs(u) < ratio_[i]) return u * x_[i];
    }
    if (i == 0) { // tail beyond zig_r (Marsaglia 1964)
      double x, y;
      do {
        x = std::log(g.uniform_open()) / zig_r;
        y = std::log(g.uniform_open());
      } while (-2. * y < x * x);
      return u < 0 ? x - zig_r : zig_r - x;
    }
    const double x = u * x_[i];
    const double f0 = std::exp(-0.5 * (x_[i] * x_[i] - x * x));
    const double f1 = std::exp(-0.5 * (x_[i + 1] * x_[i + 1] - x * x));
    if (f1 + g.uniform_open() * (f0 - f1) < 1.) return x;
  }
}

void fill_standard_normal(Xoshiro256pp& g, double* out, std::size_t n) {
  const StandardNormal& N = StandardNormal::instance();
  for (std::size_t i = 0; i < n; ++i) out[i] = N(g);
}

} // namespace periscale::randomfields
