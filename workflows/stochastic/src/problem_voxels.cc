// The voxel keys of the problem section: a shape cut from a label image in HDF5 (a segmented
// CT scan, a microstructure's phase ids) and a body's materials by label.
#include "periscale/core/errors.h"
#include "periscale/core/hdf5_io.h"
#include "periscale/workflows/app.h"
#include "periscale/workflows/impact_parameters.h"
#include "periscale/workflows/problem_parameters.h"
#include "problem_sections.h"

#include <cmath>

namespace periscale::workflows::problem_detail {

using dealii::ParameterHandler;
using namespace periscale::peridynamics;

Shape voxel_shape(ParameterHandler& prm, const std::filesystem::path& base,
                  const std::string& where) {
  std::string file = prm.get("labels_hdf5_file");
  const std::string dataset = prm.get("labels_dataset");
  if (file.empty())
    throw InvalidParameter(where + "/labels_hdf5_file", "(empty)",
                           "an HDF5 file with a 3-D label image (shape = voxels)");
  if (std::filesystem::path(file).is_relative()) file = (base / file).string();
  std::vector<double> v;
  std::vector<std::uint64_t> dims;
  try {
    v = h5::File::open_read(file).read_doubles(dataset, &dims);
  } catch (const std::exception& e) {
    throw InvalidParameter(where + "/labels_hdf5_file", file,
                           "a readable HDF5 file with the dataset " + dataset, e.what());
  }
  if (dims.size() != 3)
    throw InvalidParameter(where + "/labels_dataset", dataset,
                           "a three-dimensional dataset (x, y, z), not " +
                               std::to_string(dims.size()) + "-dimensional");
  std::vector<std::int32_t> labels(v.size());
  for (std::size_t k = 0; k < v.size(); ++k) {
    if (!(v[k] == std::round(v[k])) || std::abs(v[k]) > 2e9)
      throw InvalidParameter(where + "/labels_dataset", format_double(v[k]),
                             "integer labels (" + file + ")");
    labels[k] = std::int32_t(v[k]);
  }
  std::vector<std::int32_t> inside;
  for (const auto& t : split_list(prm.get("labels"))) {
    std::size_t used = 0;
    long x = 0;
    try {
      x = std::stol(t, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != t.size() || t.empty())
      throw InvalidParameter(where + "/labels", prm.get("labels"),
                             "comma-separated integer labels, or empty");
    inside.push_back(std::int32_t(x));
  }
  return Shape::voxels(parse3(prm.get("corner"), where + "/corner"), prm.get_double("voxel_size"),
                       {std::size_t(dims[0]), std::size_t(dims[1]), std::size_t(dims[2])},
                       std::move(labels), std::move(inside));
}

std::vector<std::pair<std::int32_t, Material>> label_materials(ParameterHandler& prm,
                                                               const std::string& where,
                                                               bool voxels,
                                                               double compressive_yield_ratio) {
  std::vector<std::pair<std::int32_t, Material>> by_label;
  for (const auto& item : split_list(prm.get("label_materials"))) {
    const std::string entry = where + "/label_materials";
    if (!voxels)
      throw InvalidParameter(entry, prm.get("label_materials"), "empty unless shape = voxels");
    const auto colon = item.find(':');
    std::size_t used = 0;
    long label = 0;
    try {
      label = std::stol(item.substr(0, colon), &used);
    } catch (const std::exception&) {
      used = 0;
    }
    const auto trim = [](std::string t) {
      t.erase(0, t.find_first_not_of(' '));
      t.erase(t.find_last_not_of(' ') + 1);
      return t;
    };
    if (colon == std::string::npos || used == 0 || trim(item.substr(used, colon - used)) != "")
      throw InvalidParameter(entry, item, "LABEL: PRESET pairs, e.g. 1: westerly_granite");
    Material m = table1_material(trim(item.substr(colon + 1)), entry);
    m.compressive_yield_ratio = compressive_yield_ratio; // one ratio per body
    by_label.emplace_back(std::int32_t(label), m);
  }
  return by_label;
}

} // namespace periscale::workflows::problem_detail
