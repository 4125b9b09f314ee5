#pragma once
// Shapes of bodies and of boundary-condition regions: boxes, cylinders and spheres, combined by
// union and difference (holes, notches), and voxel label images (a segmented CT scan, a
// microstructure): the voxels whose label is one of a set. A body of any shape fills the lattice of
// its bounding box and keeps the nodes inside the shape (Lattice); a region selects the nodes
// inside it. Plain data: set up once, tested node by node (never in a hot loop).
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace periscale::peridynamics {

enum class ShapeKind { box, cylinder, sphere, union_of, difference, voxels };

struct Shape {
  ShapeKind kind = ShapeKind::box;
  std::array<double, 3> corner{0., 0., 0.}; // box: min corner [m]
  std::array<double, 3> size{0., 0., 0.};   // box: edge lengths [m]
  std::array<double, 3> centre{0., 0., 0.}; // cylinder (middle of its axis), sphere [m]
  std::array<double, 3> axis{0., 0., 1.};   // cylinder: axis direction (normalised on use)
  double radius = 0.;                       // cylinder, sphere [m]
  double length = 0.;                       // cylinder: along the axis [m]
  std::vector<Shape> parts; // union_of: inside any; difference: inside parts[0], in no other
  // voxels: a label image of voxel_dims voxels (C order, z fastest) of edge voxel_size [m], its
  // min corner at `corner`; inside: the voxels whose label is in inside_labels (empty: every
  // label > 0)
  std::array<std::size_t, 3> voxel_dims{0, 0, 0};
  double voxel_size = 0.;
  std::shared_ptr<const std::vector<std::int32_t>> voxel_labels;
  std::vector<std::int32_t> inside_labels;

  static Shape box(const std::array<double, 3>& corner, const std::array<double, 3>& size);
  static Shape cylinder(const std::array<double, 3>& centre, const std::array<double, 3>& axis,
                        double radius, double length);
  static Shape sphere(const std::array<double, 3>& centre, double radius);
  static Shape union_of(std::vector<Shape> parts);
  static Shape difference(Shape from, std::vector<Shape> removed);
  static Shape voxels(const std::array<double, 3>& corner, double voxel_size,
                      const std::array<std::size_t, 3>& dims, std::vector<std::int32_t> labels,
                      std::vector<std::int32_t> inside_labels = {});
};

// The label of the voxel holding x (a voxels shape; points on the image's faces belong to the
// outermost voxels), -1 outside the image.
std::int64_t voxel_label(const Shape& s, const std::array<double, 3>& x);

// Whether point x [m] lies in the shape (its boundary included, to 1e-12 of its size, so that
// lattice nodes exactly on a face count as inside).
bool contains(const Shape& s, const std::array<double, 3>& x);
// Axis-aligned box {min, max} [m] that holds the shape (for a difference: its first part's).
std::array<std::array<double, 3>, 2> bounding_box(const Shape& s);
// Throws InvalidParameter naming `where` for a shape with a non-positive or non-finite size,
// a zero axis, or an empty union / difference.
void validate(const Shape& s, const std::string& where);
// Volume [m^3] of a box, cylinder, sphere or voxel image's inside voxels (NaN for a union or
// difference).
double volume(const Shape& s);

} // namespace periscale::peridynamics
