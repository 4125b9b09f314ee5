#include "collective_h5.h"

#include <hdf5.h>

#include <stdexcept>
#include <vector>

#ifndef H5_HAVE_PARALLEL
#error "periscale needs the MPI-parallel build of HDF5 (Debian: libhdf5-mpi-dev, hdf5-openmpi)"
#endif

namespace periscale::peridynamics::detail {

namespace {
struct Closer {
  hid_t id;
  herr_t (*close)(hid_t);
  ~Closer() {
    if (id >= 0) close(id);
  }
};
} // namespace

void CollectiveFile::agree(const std::string& what) {
  int mine = error_.empty() ? 0 : 1, any = 0;
  MPI_Allreduce(&mine, &any, 1, MPI_INT, MPI_MAX, comm_);
  if (!any) return;
  // the lowest failing rank's message, on every rank
  int rank = 0, first = 0;
  MPI_Comm_rank(comm_, &rank);
  int candidate = mine ? rank : 1 << 30;
  MPI_Allreduce(&candidate, &first, 1, MPI_INT, MPI_MIN, comm_);
  std::string message = rank == first ? error_ : std::string();
  int len = int(message.size());
  MPI_Bcast(&len, 1, MPI_INT, first, comm_);
  message.resize(std::size_t(len));
  MPI_Bcast(message.data(), len, MPI_CHAR, first, comm_);
  error_ = message.empty() ? "HDF5 error: " + what : message;
  throw std::runtime_error(error_ + " (collective write of " + path_ + ")");
}

CollectiveFile::CollectiveFile(const std::string& path, MPI_Comm comm) : comm_(comm), path_(path) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  Closer fapl{H5Pcreate(H5P_FILE_ACCESS), H5Pclose};
  if (fapl.id < 0 || H5Pset_fapl_mpio(fapl.id, comm, MPI_INFO_NULL) < 0)
    error_ = "HDF5 error: MPI-IO file access list";
  else if ((id_ = H5Fcreate(path.c_str(), H5F_ACC_EXCL, H5P_DEFAULT, fapl.id)) < 0)
    error_ = "HDF5 error: cannot create " + path + " with MPI-IO";
  if (error_.empty()) {
    dxpl_ = H5Pcreate(H5P_DATASET_XFER);
    if (dxpl_ < 0 || H5Pset_dxpl_mpio(dxpl_, H5FD_MPIO_COLLECTIVE) < 0)
      error_ = "HDF5 error: collective transfer list";
  }
  try {
    agree("create");
  } catch (...) {
    if (dxpl_ >= 0) H5Pclose(dxpl_);
    if (id_ >= 0) H5Fclose(id_); // (created on some ranks only: not seen with one file system)
    id_ = -1;
    throw;
  }
}

CollectiveFile::~CollectiveFile() {
  if (dxpl_ >= 0) H5Pclose(dxpl_);
  if (id_ >= 0) H5Fclose(id_);
}

void CollectiveFile::close() {
  if (dxpl_ >= 0) H5Pclose(dxpl_);
  dxpl_ = -1;
  const hid_t id = id_;
  id_ = -1;
  if (id >= 0 && H5Fclose(id) < 0) error_ = "HDF5 error: cannot close " + path_;
  agree("close");
}

void CollectiveFile::write_any(const std::string& name, std::uint64_t rows, std::uint64_t cols,
                               std::uint64_t col_begin, std::uint64_t col_count, std::int64_t type,
                               const void* data, std::uint64_t stride) {
  if (error_.empty()) {
    const int nd = rows ? 2 : 1;
    const hsize_t fdims[2] = {rows ? rows : cols, cols};
    const hsize_t start[2] = {rows ? 0 : col_begin, col_begin};
    const hsize_t count[2] = {rows ? rows : col_count, col_count};
    const hsize_t mdims[2] = {rows ? rows : col_count, rows ? std::max(stride, col_count) : 0};
    Closer fspace{H5Screate_simple(nd, fdims, nullptr), H5Sclose};
    Closer mspace{H5Screate_simple(nd, mdims, nullptr), H5Sclose};
    Closer ds{fspace.id < 0 ? -1
                            : H5Dcreate2(id_, name.c_str(), type, fspace.id, H5P_DEFAULT,
                                         H5P_DEFAULT, H5P_DEFAULT),
              H5Dclose};
    herr_t status = ds.id < 0 || mspace.id < 0 ? -1 : 0;
    if (status >= 0 && col_count == 0) { // a rank without nodes still joins the collective write
      status = std::min(H5Sselect_none(fspace.id), H5Sselect_none(mspace.id));
    } else if (status >= 0) {
      const hsize_t zero[2] = {0, 0};
      status =
          std::min(H5Sselect_hyperslab(fspace.id, H5S_SELECT_SET, rows ? start : start + 1, nullptr,
                                       count, nullptr),
                   H5Sselect_hyperslab(mspace.id, H5S_SELECT_SET, zero, nullptr, count, nullptr));
    }
    if (status >= 0) status = H5Dwrite(ds.id, type, mspace.id, fspace.id, dxpl_, data);
    if (status < 0) error_ = "HDF5 error: cannot write " + name;
  }
  agree("write " + name);
}

void CollectiveFile::write_columns(const std::string& name, std::uint64_t rows, std::uint64_t cols,
                                   std::uint64_t col_begin, std::uint64_t col_count,
                                   const double* data, std::uint64_t stride) {
  write_any(name, rows, cols, col_begin, col_count, H5T_NATIVE_DOUBLE, data, stride);
}
void CollectiveFile::write_columns(const std::string& name, std::uint64_t rows, std::uint64_t cols,
                                   std::uint64_t col_begin, std::uint64_t col_count,
                                   const std::uint8_t* data, std::uint64_t stride) {
  write_any(name, rows, cols, col_begin, col_count, H5T_NATIVE_UINT8, data, stride);
}

} // namespace periscale::peridynamics::detail
