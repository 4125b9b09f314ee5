#pragma once
// A regular lattice of nx x ny x nz points (dim = number of axes in use), spacing in metres.
// Values on it are stored in C order: index (i, j, k) -> (i * ny + j) * nz + k, k fastest,
// matching the HDF5 layout (nx, ny, nz).
#include <array>
#include <cstddef>
#include <string>

namespace periscale::randomfields {

struct Lattice {
  int dim = 2;
  std::array<std::size_t, 3> n{1, 1, 1};     // points per axis; axes >= dim have n = 1
  std::array<double, 3> spacing{1., 1., 1.}; // [m]

  static Lattice make(int dim, std::array<std::size_t, 3> n, std::array<double, 3> spacing);
  std::size_t size() const { return n[0] * n[1] * n[2]; }
  // Throws InvalidParameter (names 'lattice/n[i]', 'lattice/spacing[i]', 'lattice/dim').
  void validate() const;
  std::string describe() const;
};

} // namespace periscale::randomfields
