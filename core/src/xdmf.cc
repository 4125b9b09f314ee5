#include "periscale/core/xdmf.h"

#include "periscale/core/hdf5_io.h"

#include <iomanip>
#include <sstream>
#include <stdexcept>

namespace periscale::xdmf {

namespace {
std::uint64_t product(const std::vector<std::uint64_t>& d) {
  std::uint64_t p = 1;
  for (auto v : d) p *= v;
  return p;
}
std::string join(const std::vector<std::uint64_t>& d) {
  std::ostringstream os;
  for (std::size_t i = 0; i < d.size(); ++i) os << (i ? " " : "") << d[i];
  return os.str();
}
std::string escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
    case '&':
      o += "&amp;";
      break;
    case '<':
      o += "&lt;";
      break;
    case '>':
      o += "&gt;";
      break;
    case '"':
      o += "&quot;";
      break;
    default:
      o += c;
    }
  }
  return o;
}
std::string data_item(const Data& d) {
  const char* number = "Float";
  int precision = 8;
  switch (d.type) {
  case NumberType::float64:
    break;
  case NumberType::float32:
    precision = 4;
    break;
  case NumberType::int32:
    number = "Int";
    precision = 4;
    break;
  case NumberType::uint8:
    number = "UChar";
    precision = 1;
    break;
  }
  std::ostringstream os;
  os << "<DataItem Format=\"HDF\" NumberType=\"" << number << "\" Precision=\"" << precision
     << "\" Dimensions=\"" << join(d.dims) << "\">" << escape(d.file) << ":" << escape(d.dataset)
     << "</DataItem>";
  return os.str();
}
std::uint64_t nodes(const Grid& g) {
  if (g.coordinates.dims.size() != 2 || g.coordinates.dims[1] != 3)
    throw std::invalid_argument("xdmf: grid " + g.name + ": coordinates must be N x 3");
  return g.coordinates.dims[0];
}
} // namespace

std::string to_xml(const std::string& name, const std::vector<Grid>& grids, Collection kind) {
  std::ostringstream x;
  x << std::setprecision(17);
  x << "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n<Domain>\n";
  if (kind != Collection::none)
    x << "<Grid Name=\"" << escape(name) << "\" GridType=\"Collection\" CollectionType=\""
      << (kind == Collection::temporal ? "Temporal" : "Spatial") << "\">\n";
  else if (grids.size() != 1)
    throw std::invalid_argument("xdmf: " + name + ": one grid expected without a collection");
  for (const auto& g : grids) {
    const std::uint64_t n = nodes(g);
    x << " <Grid Name=\"" << escape(g.name) << "\" GridType=\"Uniform\">\n";
    if (kind == Collection::temporal) {
      if (!std::isfinite(g.time))
        throw std::invalid_argument("xdmf: grid " + g.name +
                                    " of a temporal collection has no time");
      x << "  <Time Value=\"" << g.time << "\"/>\n";
    }
    if (g.lattice_dims.empty()) {
      // one vertex cell per node, listed explicitly: without the connectivity ParaView's XDMF3
      // reader makes no cells and draws nothing (test workflow.paraview.every_xdmf counts them)
      // (at most N cells: nodes that are not drawn, a shaped body's removed ones, have none)
      if (g.connectivity.dims.size() != 1 || g.connectivity.dims[0] > n ||
          g.connectivity.type != NumberType::int32)
        throw std::invalid_argument("xdmf: point set " + g.name +
                                    " needs its connectivity (at most N int32 node indices)");
      x << "  <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << g.connectivity.dims[0]
        << "\" NodesPerElement=\"1\">" << data_item(g.connectivity) << "</Topology>\n";
    } else {
      if (product(g.lattice_dims) != n || g.lattice_dims.size() < 2 || g.lattice_dims.size() > 3)
        throw std::invalid_argument("xdmf: grid " + g.name +
                                    ": lattice dimensions do not match the coordinates");
      x << "  <Topology TopologyType=\"" << (g.lattice_dims.size() == 3 ? "3DSMesh" : "2DSMesh")
        << "\" Dimensions=\"" << join(g.lattice_dims) << "\"/>\n";
    }
    x << "  <Geometry GeometryType=\"XYZ\">" << data_item(g.coordinates) << "</Geometry>\n";
    for (const auto& a : g.attributes) {
      // N values: a scalar; N x 3: a vector (velocity, displacement)
      const bool vector = a.data.dims.size() == 2 && a.data.dims[1] == 3;
      if (product(a.data.dims) != (vector ? 3 * n : n))
        throw std::invalid_argument("xdmf: attribute " + a.name + " of grid " + g.name + " has " +
                                    std::to_string(product(a.data.dims)) + " values for " +
                                    std::to_string(n) + " nodes");
      x << "  <Attribute Name=\"" << escape(a.name) << "\" AttributeType=\""
        << (vector ? "Vector" : "Scalar") << "\" Center=\"Node\">" << data_item(a.data)
        << "</Attribute>\n";
    }
    x << " </Grid>\n";
  }
  if (kind != Collection::none) x << "</Grid>\n";
  x << "</Domain>\n</Xdmf>\n";
  return x.str();
}

std::vector<std::int32_t> vertex_connectivity(std::uint64_t n) {
  std::vector<std::int32_t> c(n);
  for (std::uint64_t i = 0; i < n; ++i) c[i] = std::int32_t(i);
  return c;
}

void write(const std::string& xdmf_path, const std::string& name, const std::vector<Grid>& grids,
           Collection kind) {
  h5::write_text_atomic(xdmf_path, to_xml(name, grids, kind));
}

} // namespace periscale::xdmf
