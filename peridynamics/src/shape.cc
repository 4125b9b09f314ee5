#include "periscale/peridynamics/shape.h"

#include "periscale/core/errors.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace periscale::peridynamics {

Shape Shape::box(const std::array<double, 3>& corner, const std::array<double, 3>& size) {
  Shape s;
  s.kind = ShapeKind::box;
  s.corner = corner;
  s.size = size;
  return s;
}
Shape Shape::cylinder(const std::array<double, 3>& centre, const std::array<double, 3>& axis,
                      double radius, double length) {
  Shape s;
  s.kind = ShapeKind::cylinder;
  s.centre = centre;
  s.axis = axis;
  s.radius = radius;
  s.length = length;
  return s;
}
Shape Shape::sphere(const std::array<double, 3>& centre, double radius) {
  Shape s;
  s.kind = ShapeKind::sphere;
  s.centre = centre;
  s.radius = radius;
  return s;
}
Shape Shape::union_of(std::vector<Shape> parts) {
  Shape s;
  s.kind = ShapeKind::union_of;
  s.parts = std::move(parts);
  return s;
}
Shape Shape::difference(Shape from, std::vector<Shape> removed) {
  Shape s;
  s.kind = ShapeKind::difference;
  s.parts.push_back(std::move(from));
  for (auto& r : removed) s.parts.push_back(std::move(r));
  return s;
}

Shape Shape::voxels(const std::array<double, 3>& corner, double voxel_size,
                    const std::array<std::size_t, 3>& dims, std::vector<std::int32_t> labels,
                    std::vector<std::int32_t> inside_labels) {
  Shape s;
  s.kind = ShapeKind::voxels;
  s.corner = corner;
  s.voxel_size = voxel_size;
  s.voxel_dims = dims;
  for (int a = 0; a < 3; ++a) s.size[a] = double(dims[a]) * voxel_size;
  s.voxel_labels = std::make_shared<const std::vector<std::int32_t>>(std::move(labels));
  s.inside_labels = std::move(inside_labels);
  return s;
}

std::int64_t voxel_label(const Shape& s, const std::array<double, 3>& x) {
  if (s.kind != ShapeKind::voxels || !s.voxel_labels) return -1;
  std::size_t idx[3];
  for (int a = 0; a < 3; ++a) {
    const double u = (x[a] - s.corner[a]) / s.voxel_size;
    const double n = double(s.voxel_dims[a]);
    if (u < -1e-9 || u > n + 1e-9) return -1;
    idx[a] = std::size_t(std::clamp(std::floor(u), 0., n - 1.));
  }
  return (*s.voxel_labels)[(idx[0] * s.voxel_dims[1] + idx[1]) * s.voxel_dims[2] + idx[2]];
}

namespace {
std::array<double, 3> unit(const std::array<double, 3>& a) {
  const double n = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
  return {a[0] / n, a[1] / n, a[2] / n};
}
double extent(const Shape& s) { // a length scale for the boundary tolerance
  switch (s.kind) {
  case ShapeKind::box:
    return std::max({s.size[0], s.size[1], s.size[2]});
  case ShapeKind::cylinder:
    return std::max(s.radius, s.length);
  case ShapeKind::sphere:
    return s.radius;
  case ShapeKind::voxels:
    return std::max({s.size[0], s.size[1], s.size[2]});
  default:
    return 0.;
  }
}
} // namespace

bool contains(const Shape& s, const std::array<double, 3>& x) {
  const double tol = 1e-12 * extent(s);
  switch (s.kind) {
  case ShapeKind::box:
    for (int a = 0; a < 3; ++a)
      if (x[a] < s.corner[a] - tol || x[a] > s.corner[a] + s.size[a] + tol) return false;
    return true;
  case ShapeKind::sphere: {
    double r2 = 0.;
    for (int a = 0; a < 3; ++a) r2 += (x[a] - s.centre[a]) * (x[a] - s.centre[a]);
    return std::sqrt(r2) <= s.radius + tol;
  }
  case ShapeKind::cylinder: {
    const auto n = unit(s.axis);
    const std::array<double, 3> d{x[0] - s.centre[0], x[1] - s.centre[1], x[2] - s.centre[2]};
    const double along = d[0] * n[0] + d[1] * n[1] + d[2] * n[2];
    if (std::abs(along) > 0.5 * s.length + tol) return false;
    double r2 = 0.;
    for (int a = 0; a < 3; ++a) r2 += (d[a] - along * n[a]) * (d[a] - along * n[a]);
    return std::sqrt(r2) <= s.radius + tol;
  }
  case ShapeKind::union_of:
    return std::any_of(s.parts.begin(), s.parts.end(),
                       [&](const Shape& p) { return contains(p, x); });
  case ShapeKind::difference:
    if (s.parts.empty() || !contains(s.parts[0], x)) return false;
    for (std::size_t k = 1; k < s.parts.size(); ++k)
      if (contains(s.parts[k], x)) return false;
    return true;
  case ShapeKind::voxels: {
    const std::int64_t l = voxel_label(s, x);
    if (s.inside_labels.empty()) return l > 0;
    return std::find(s.inside_labels.begin(), s.inside_labels.end(), l) != s.inside_labels.end();
  }
  }
  return false;
}

std::array<std::array<double, 3>, 2> bounding_box(const Shape& s) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  std::array<std::array<double, 3>, 2> b{{{inf, inf, inf}, {-inf, -inf, -inf}}};
  switch (s.kind) {
  case ShapeKind::box:
  case ShapeKind::voxels:
    for (int a = 0; a < 3; ++a) {
      b[0][a] = s.corner[a];
      b[1][a] = s.corner[a] + s.size[a];
    }
    return b;
  case ShapeKind::sphere:
    for (int a = 0; a < 3; ++a) {
      b[0][a] = s.centre[a] - s.radius;
      b[1][a] = s.centre[a] + s.radius;
    }
    return b;
  case ShapeKind::cylinder: {
    // the disc ends' extents: along a, a disc of normal n reaches r sqrt(1 - n_a^2)
    const auto n = unit(s.axis);
    for (int a = 0; a < 3; ++a) {
      const double half =
          0.5 * s.length * std::abs(n[a]) + s.radius * std::sqrt(std::max(0., 1. - n[a] * n[a]));
      b[0][a] = s.centre[a] - half;
      b[1][a] = s.centre[a] + half;
    }
    return b;
  }
  case ShapeKind::union_of:
    for (const auto& p : s.parts) {
      const auto q = bounding_box(p);
      for (int a = 0; a < 3; ++a) {
        b[0][a] = std::min(b[0][a], q[0][a]);
        b[1][a] = std::max(b[1][a], q[1][a]);
      }
    }
    return b;
  case ShapeKind::difference:
    return s.parts.empty() ? b : bounding_box(s.parts[0]);
  }
  return b;
}

void validate(const Shape& s, const std::string& where) {
  auto positive = [&](const std::string& what, double v) {
    require_in_range(where + "/" + what, v, 0., 1e6, true);
  };
  auto finite3 = [&](const std::string& what, const std::array<double, 3>& v) {
    for (double x : v)
      if (!std::isfinite(x) || std::abs(x) > 1e6)
        throw InvalidParameter(where + "/" + what, format_double(x), "finite, |x| <= 1e6 m");
  };
  switch (s.kind) {
  case ShapeKind::box:
    finite3("corner", s.corner);
    for (double v : s.size) positive("size", v);
    return;
  case ShapeKind::sphere:
    finite3("centre", s.centre);
    positive("radius", s.radius);
    return;
  case ShapeKind::cylinder: {
    finite3("centre", s.centre);
    finite3("axis", s.axis);
    positive("radius", s.radius);
    positive("length", s.length);
    const double n =
        std::sqrt(s.axis[0] * s.axis[0] + s.axis[1] * s.axis[1] + s.axis[2] * s.axis[2]);
    if (!(n > 0.)) throw InvalidParameter(where + "/axis", "0, 0, 0", "a non-zero direction");
    return;
  }
  case ShapeKind::union_of:
  case ShapeKind::difference:
    if (s.parts.empty() || (s.kind == ShapeKind::difference && s.parts.size() < 2))
      throw InvalidParameter(
          where + "/parts", std::to_string(s.parts.size()),
          s.kind == ShapeKind::union_of ? ">= 1 shape" : ">= 2 shapes (the first minus the rest)");
    for (std::size_t k = 0; k < s.parts.size(); ++k)
      validate(s.parts[k], where + "/parts[" + std::to_string(k) + "]");
    return;
  case ShapeKind::voxels: {
    finite3("corner", s.corner);
    positive("voxel_size", s.voxel_size);
    const std::size_t n = s.voxel_dims[0] * s.voxel_dims[1] * s.voxel_dims[2];
    if (n == 0 || !s.voxel_labels || s.voxel_labels->size() != n)
      throw InvalidParameter(where + "/labels_hdf5_file",
                             std::to_string(s.voxel_labels ? s.voxel_labels->size() : 0) +
                                 " labels",
                             "a three-dimensional label image (nx x ny x nz >= 1 voxels)");
    return;
  }
  }
}

double volume(const Shape& s) {
  switch (s.kind) {
  case ShapeKind::box:
    return s.size[0] * s.size[1] * s.size[2];
  case ShapeKind::cylinder:
    return std::numbers::pi * s.radius * s.radius * s.length;
  case ShapeKind::sphere:
    return 4. / 3. * std::numbers::pi * s.radius * s.radius * s.radius;
  case ShapeKind::voxels: {
    std::size_t n = 0;
    for (const std::int32_t l : *s.voxel_labels)
      n += s.inside_labels.empty() ? l > 0
                                   : std::find(s.inside_labels.begin(), s.inside_labels.end(), l) !=
                                         s.inside_labels.end();
    return double(n) * s.voxel_size * s.voxel_size * s.voxel_size;
  }
  default:
    return NAN;
  }
}

} // namespace periscale::peridynamics
