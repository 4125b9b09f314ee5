#include "periscale/randomfields/lattice.h"

#include "periscale/core/errors.h"

#include <cmath>
#include <limits>

namespace periscale::randomfields {

Lattice Lattice::make(int dim, std::array<std::size_t, 3> n, std::array<double, 3> spacing) {
  Lattice l;
  l.dim = dim;
  l.n = n;
  l.spacing = spacing;
  for (int a = dim; a < 3; ++a) {
    if (a >= 0) l.n[a] = 1;
  }
  l.validate();
  return l;
}

void Lattice::validate() const {
  if (dim < 1 || dim > 3) throw InvalidParameter("lattice/dim", std::to_string(dim), "{1, 2, 3}");
  const char* axis[3] = {"nx", "ny", "nz"};
  for (int a = 0; a < dim; ++a) {
    if (n[a] < 1)
      throw InvalidParameter(std::string("lattice/") + axis[a], std::to_string(n[a]),
                             "integer >= 1 (zero-size grid)");
    require_in_range("lattice/spacing", spacing[a], 0., std::numeric_limits<double>::infinity(),
                     true, true);
  }
  for (int a = dim; a < 3; ++a)
    if (n[a] != 1)
      throw InvalidParameter(std::string("lattice/") + axis[a], std::to_string(n[a]),
                             "1 for an axis beyond dim");
}

std::string Lattice::describe() const {
  std::string s;
  for (int a = 0; a < dim; ++a) {
    if (a) s.push_back('x');
    s.append(std::to_string(n[a]));
  }
  return s;
}

} // namespace periscale::randomfields
