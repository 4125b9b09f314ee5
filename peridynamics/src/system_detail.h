#pragma once
// What the System's sources (system*.cc) share and nothing else sees.
#include "periscale/peridynamics/bond_models.h"

#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <limits>
#include <vector>

namespace periscale::peridynamics {
namespace {
constexpr std::uint8_t intact = bond_intact, broken = bond_broken, absent = bond_absent;
constexpr double inf = std::numeric_limits<double>::infinity();

// Resize v to n and return the whole pages of its storage past n to the system (madvise
// MADV_DONTNEED: they no longer count in the resident set; v keeps its capacity, and a page
// touched again comes back zeroed). Shrinking without a second buffer.
template <class T> void release_pages_past(std::vector<T>& v, std::size_t n) {
  v.resize(n);
  const auto page = std::uintptr_t(sysconf(_SC_PAGESIZE));
  const auto lo = (reinterpret_cast<std::uintptr_t>(v.data() + n) + page - 1) / page * page;
  const auto hi = reinterpret_cast<std::uintptr_t>(v.data() + v.capacity()) / page * page;
  if (hi > lo) madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_DONTNEED);
}
} // namespace
} // namespace periscale::peridynamics
