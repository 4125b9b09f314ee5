#pragma once
// Portable, reproducible random numbers. The standard library's distributions differ between
// implementations, so the normal variates are our own (ziggurat, Doornik 2005 "An improved
// ziggurat method", 128 layers) over xoshiro256++ (Blackman & Vigna 2018).
// Streams: a generator is seeded from (seed, stream ids...) through splitmix64, so every block
// of a field and every realization has its own independent stream, whatever thread draws it.
#include <array>
#include <cmath>
#include <cstdint>

namespace periscale::randomfields {

constexpr std::uint64_t splitmix64(std::uint64_t& state) {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// A 64-bit key from a seed and up to three stream indices (order matters).
constexpr std::uint64_t stream_key(std::uint64_t seed, std::uint64_t a, std::uint64_t b = 0,
                                   std::uint64_t c = 0) {
  std::uint64_t s = seed;
  std::uint64_t k = splitmix64(s);
  for (std::uint64_t v : {a, b, c}) {
    s = k ^ (v + 0x632BE59BD9B4E019ull);
    k = splitmix64(s);
  }
  return k;
}

class Xoshiro256pp {
public:
  explicit Xoshiro256pp(std::uint64_t key) {
    std::uint64_t s = key;
    for (auto& w : s_) w = splitmix64(s);
  }
  std::uint64_t operator()() {
    const std::uint64_t result = rotl(s_[0] + s_[3], 23) + s_[0];
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  // Uniform on (0, 1): never 0, so log() is safe.
  double uniform_open() {
    return (static_cast<double>(static_cast<std::int64_t>((*this)() >> 11)) + 0.5) * 0x1.0p-53;
  }

private:
  static constexpr std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::array<std::uint64_t, 4> s_{};
};

// Standard normal variates by the ziggurat method. Tables are built once (thread-safe static).
class StandardNormal {
public:
  // Fast path inline (about 99 % of draws): one 64-bit word gives the sign/abscissa (53 bits)
  // and the layer (7 low bits).
  double operator()(Xoshiro256pp& g) const {
    const std::uint64_t bits = g();
    const double u =
        2. * ((static_cast<double>(static_cast<std::int64_t>(bits >> 11)) + 0.5) * 0x1.0p-53) - 1.;
    const int i = static_cast<int>(bits & 0x7F);
    if (std::abs(u) < ratio_[i]) [[likely]]
      return u * x_[i];
    return slow_path(g, u, i);
  }
  static const StandardNormal& instance();

private:
  StandardNormal();
  double slow_path(Xoshiro256pp& g, double u, int i) const;
  static constexpr int layers = 128;
  std::array<double, layers + 1> x_{};
  std::array<double, layers> ratio_{};
};

// Fill out[0..n) with N(0,1) from generator g.
void fill_standard_normal(Xoshiro256pp& g, double* out, std::size_t n);

// Standard normal CDF and upper tail Q(z) = 1 - Phi(z), accurate in both tails.
inline double normal_cdf(double z) {
  return 0.5 * std::erfc(-z / std::sqrt(2.));
}
inline double normal_upper_tail(double z) {
  return 0.5 * std::erfc(z / std::sqrt(2.));
}

} // namespace periscale::randomfields
