#pragma once
// Internal to periscale_core: the small helpers hdf5_io.cc and hdf5_parallel.cc share.
#include <hdf5.h>

#include <stdexcept>
#include <string>

namespace periscale::h5::detail {
inline void check(herr_t status, const std::string& what) {
  if (status < 0) throw std::runtime_error("HDF5 error: " + what);
}
inline hid_t check_id(hid_t id, const std::string& what) {
  if (id < 0) throw std::runtime_error("HDF5 error: " + what);
  return id;
}
struct Closer {
  hid_t id;
  herr_t (*close)(hid_t);
  ~Closer() {
    if (id >= 0) close(id);
  }
};
} // namespace periscale::h5::detail
