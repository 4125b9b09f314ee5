#pragma once
// The one hash of periscale: 64-bit FNV-1a, for state hashes (bit-identity checks), run
// signatures and input-file content. Not cryptographic; stable across builds and machines.
#include <cstddef>
#include <cstdint>
#include <string_view>

namespace periscale {

class Fnv1a {
public:
  Fnv1a() = default;
  // continue a hash whose value() so far is `state` (a hash computed in parts, in order)
  explicit Fnv1a(std::uint64_t state) : h_(state) {}
  void add(const void* data, std::size_t bytes) {
    const auto* c = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < bytes; ++i) h_ = (h_ ^ c[i]) * 1099511628211ull;
  }
  std::uint64_t value() const { return h_; }

private:
  std::uint64_t h_ = 1469598103934665603ull;
};

inline std::uint64_t fnv1a(std::string_view text) {
  Fnv1a h;
  h.add(text.data(), text.size());
  return h.value();
}

} // namespace periscale
