#include "periscale/core/hdf5_parallel.h"
#include "periscale/core/hdf5_io.h"

#include "hdf5_detail.h"

#include <algorithm>
#include <filesystem>
#include <stdexcept>

namespace periscale::h5 {

using detail::check;
using detail::check_id;
using detail::Closer;

#ifndef H5_HAVE_PARALLEL
#error "periscale needs the MPI-parallel build of HDF5 (Debian: libhdf5-mpi-dev, hdf5-openmpi)"
#endif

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

void CollectiveFile::write_block(const std::string& name, int nd, const std::uint64_t* fdims,
                                 const std::uint64_t* start, const std::uint64_t* count,
                                 const std::uint64_t* mdims, bool empty, std::int64_t type,
                                 const void* data) {
  static_assert(sizeof(hsize_t) == sizeof(std::uint64_t));
  if (error_.empty()) {
    const auto* fd = reinterpret_cast<const hsize_t*>(fdims);
    const auto* st = reinterpret_cast<const hsize_t*>(start);
    const auto* ct = reinterpret_cast<const hsize_t*>(count);
    Closer fspace{H5Screate_simple(nd, fd, nullptr), H5Sclose};
    Closer mspace{H5Screate_simple(nd, reinterpret_cast<const hsize_t*>(mdims), nullptr), H5Sclose};
    Closer ds{fspace.id < 0 ? -1
                            : H5Dcreate2(id_, name.c_str(), type, fspace.id, H5P_DEFAULT,
                                         H5P_DEFAULT, H5P_DEFAULT),
              H5Dclose};
    herr_t status = ds.id < 0 || mspace.id < 0 ? -1 : 0;
    if (status >= 0 && empty) { // a rank without nodes still joins the collective write
      status = std::min(H5Sselect_none(fspace.id), H5Sselect_none(mspace.id));
    } else if (status >= 0) {
      const hsize_t zero[2] = {0, 0};
      status = std::min(H5Sselect_hyperslab(fspace.id, H5S_SELECT_SET, st, nullptr, ct, nullptr),
                        H5Sselect_hyperslab(mspace.id, H5S_SELECT_SET, zero, nullptr, ct, nullptr));
    }
    if (status >= 0) status = H5Dwrite(ds.id, type, mspace.id, fspace.id, dxpl_, data);
    if (status < 0) error_ = "HDF5 error: cannot write " + name;
  }
  agree("write " + name);
}

void CollectiveFile::write_any(const std::string& name, std::uint64_t rows, std::uint64_t cols,
                               std::uint64_t col_begin, std::uint64_t col_count, std::int64_t type,
                               const void* data, std::uint64_t stride, const About& about) {
  // rows 0: a one-dimensional dataset of cols values
  const int nd = rows ? 2 : 1;
  const std::uint64_t fdims[2] = {rows ? rows : cols, cols};
  const std::uint64_t start[2] = {rows ? 0 : col_begin, col_begin}; // (1-D: start[0] only)
  const std::uint64_t count[2] = {rows ? rows : col_count, col_count};
  const std::uint64_t mdims[2] = {rows ? rows : col_count, rows ? std::max(stride, col_count) : 0};
  write_block(name, nd, fdims, start, count, mdims, col_count == 0, type, data);
  described_.emplace_back(name, about);
}

void CollectiveFile::write_columns(const std::string& name, std::uint64_t rows, std::uint64_t cols,
                                   std::uint64_t col_begin, std::uint64_t col_count,
                                   const double* data, std::uint64_t stride, const About& about) {
  write_any(name, rows, cols, col_begin, col_count, H5T_NATIVE_DOUBLE, data, stride, about);
}
void CollectiveFile::write_columns(const std::string& name, std::uint64_t rows, std::uint64_t cols,
                                   std::uint64_t col_begin, std::uint64_t col_count,
                                   const std::uint8_t* data, std::uint64_t stride,
                                   const About& about) {
  write_any(name, rows, cols, col_begin, col_count, H5T_NATIVE_UINT8, data, stride, about);
}
void CollectiveFile::write_columns(const std::string& name, std::uint64_t cols,
                                   std::uint64_t col_begin, std::uint64_t col_count,
                                   const std::int32_t* data, const About& about) {
  write_any(name, 0, cols, col_begin, col_count, H5T_NATIVE_INT32, data, 0, about);
}

void CollectiveFile::write_rows(const std::string& name, std::uint64_t rows, std::uint64_t cols,
                                std::uint64_t row_begin, std::uint64_t row_count,
                                const double* data, const About& about) {
  const std::uint64_t fdims[2] = {rows, cols}, start[2] = {row_begin, 0},
                      count[2] = {row_count, cols},
                      mdims[2] = {std::max<std::uint64_t>(row_count, 1), cols};
  write_block(name, 2, fdims, start, count, mdims, row_count == 0, H5T_NATIVE_DOUBLE, data);
  described_.emplace_back(name, about);
}

void broadcast_string(std::string& s, int root, MPI_Comm comm) {
  int len = int(s.size());
  MPI_Bcast(&len, 1, MPI_INT, root, comm);
  s.resize(std::size_t(len));
  MPI_Bcast(s.data(), len, MPI_CHAR, root, comm);
}

void write_collectively(const std::string& path, MPI_Comm comm,
                        const std::function<void(CollectiveFile&)>& columns,
                        const std::function<void(File&)>& finish,
                        const std::function<std::string(const std::string&)>& describe_failure) {
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  std::string tmp = rank == 0 ? unique_temporary_name(path) : std::string();
  broadcast_string(tmp, 0, comm);
  std::vector<std::pair<std::string, About>> described;
  try {
    CollectiveFile f(tmp, comm);
    columns(f);
    f.close();
    described = f.described();
  } catch (const std::exception& e) { // the same on every rank (CollectiveFile agrees)
    if (rank == 0) std::filesystem::remove(tmp);
    MPI_Barrier(comm); // (every rank then sees the space without the partial file)
    throw std::runtime_error(describe_failure ? describe_failure(e.what()) : e.what());
  }
  std::string error;
  if (rank == 0) {
    try {
      auto f = File::open_for_commit(tmp, path);
      for (const auto& [name, about] : described) f.describe(name, about);
      if (finish) finish(f);
      f.commit();
    } catch (const std::exception& e) {
      error = e.what();
    }
  }
  broadcast_string(error, 0, comm);
  if (!error.empty()) throw std::runtime_error(error);
}

} // namespace periscale::h5
