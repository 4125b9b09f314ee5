// Random-field files (field_io.h).
#include "periscale/randomfields/field_io.h"

#include "periscale/core/xdmf.h"

#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace periscale::randomfields {

void write_fields_h5(const std::string& path, const Lattice& lat,
                     const std::vector<std::vector<double>>& realizations,
                     const FieldFileMetadata& meta) {
  std::vector<std::uint64_t> item;
  for (int a = 0; a < lat.dim; ++a) item.push_back(lat.n[a]);
  h5::File f = h5::File::create(path);
  // one dataset per realization (what ParaView reads: its XDMF3 reader has no hyperslabs) and
  // /realizations (n, nx, ...) as a virtual view of them for every other reader
  std::vector<std::string> names;
  for (std::size_t k = 0; k < realizations.size(); ++k) {
    if (realizations[k].size() != lat.size())
      throw std::invalid_argument("write_fields_h5: size mismatch");
    names.push_back(realization_dataset(k));
    f.write(names.back(), item, realizations[k].data(),
            {meta.field_units, "realization " + std::to_string(k) +
                                   " of the random field on the lattice nodes, axes (x, y, z) "
                                   "as the lattice has them, z fastest"});
  }
  f.write_virtual_stack("/realizations", names, item,
                        {meta.field_units, "every realization (realization, x[, y[, z]]): a "
                                           "virtual view of /fields/r<k>, z fastest"});
  const auto xyz = lattice_coordinates(lat);
  f.write("/lattice_xyz_m", {lat.size(), 3}, xyz.data(),
          {"m", "position (x, y, z) of each lattice node in storage order (N, 3)"});
  f.attribute("/realizations", "spacing_m",
              std::vector<double>(lat.spacing.begin(), lat.spacing.begin() + lat.dim));
  f.attribute("/realizations", "layout", std::string("C order (realization, x, y, z), z fastest"));
  f.attribute("/", "dim", static_cast<std::int64_t>(lat.dim));
  f.attribute("/", "seed", static_cast<std::int64_t>(meta.seed));
  for (const auto& [k, v] : meta.text) f.attribute("/", k, v);
  for (const auto& [k, v] : meta.numbers) f.attribute("/", k, v);
  f.commit();
}

std::string realization_dataset(std::size_t k) {
  return "/fields/r" + std::to_string(k);
}

std::vector<double> lattice_coordinates(const Lattice& lat, std::array<double, 3> origin) {
  std::vector<double> xyz(3 * lat.size());
  std::size_t p = 0;
  for (std::size_t i = 0; i < lat.n[0]; ++i)
    for (std::size_t j = 0; j < lat.n[1]; ++j)
      for (std::size_t k = 0; k < lat.n[2]; ++k, p += 3) {
        xyz[p] = origin[0] + double(i) * lat.spacing[0];
        xyz[p + 1] = origin[1] + (lat.dim > 1 ? double(j) * lat.spacing[1] : 0.);
        xyz[p + 2] = origin[2] + (lat.dim > 2 ? double(k) * lat.spacing[2] : 0.);
      }
  return xyz;
}

void write_fields_xdmf(const std::string& xdmf_path, const std::string& h5_file_name,
                       const Lattice& lat, std::size_t n, const std::string& attribute_name) {
  if (lat.dim < 2) return; // ParaView needs a 2D/3D grid
  std::vector<std::uint64_t> dims;
  for (int a = 0; a < lat.dim; ++a) dims.push_back(lat.n[a]);
  std::vector<xdmf::Grid> grids;
  for (std::size_t r = 0; r < n; ++r) {
    xdmf::Grid g;
    g.name = "realization_" + std::to_string(r);
    g.lattice_dims = dims;
    g.coordinates = {h5_file_name, "/lattice_xyz_m", {lat.size(), 3}};
    g.attributes.push_back({attribute_name, {h5_file_name, realization_dataset(r), dims}});
    g.time = double(r); // realizations as time steps: ParaView's time slider walks through them
    grids.push_back(std::move(g));
  }
  xdmf::write(xdmf_path, "realizations", grids, xdmf::Collection::temporal);
}

} // namespace periscale::randomfields
