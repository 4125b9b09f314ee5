#pragma once
// Parallel HDF5 (the MPI-IO driver of the OpenMPI build of HDF5 that every periscale executable
// links): a file written collectively by the ranks of a communicator, e.g. a checkpoint of a
// domain decomposition (periscale::peridynamics::System::write_checkpoint). Every
// rank calls every member in the same order with the same names and shapes; each rank writes
// only its own block of columns (the nodes it owns), so nothing is gathered. Attributes and
// small datasets are added afterwards by one rank, serially (h5::File::open_for_commit).
// A failure on any rank is made known to all after each call (no rank is left waiting in a
// collective call) and surfaces as the same exception everywhere.
#include "periscale/core/hdf5_io.h"

#include <mpi.h>

#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace periscale::h5 {

class CollectiveFile;

// A whole file written by the ranks of comm, appearing under `path` only complete: (1) every
// rank calls `columns` on a CollectiveFile at a temporary name (its own columns); a failure,
// agreed on every rank, removes the file and is thrown on every rank, its message passed
// through `describe_failure` when given (e.g. to add the space the file needed); (2) rank 0
// alone calls `finish` on the file opened for commit (attributes, small datasets) and commits
// it (sync, rename); its failure is thrown on every rank too. The units and description of
// each collectively written dataset (its About) are added by rank 0 before `finish`.
void write_collectively(
    const std::string& path, MPI_Comm comm, const std::function<void(CollectiveFile&)>& columns,
    const std::function<void(File&)>& finish,
    const std::function<std::string(const std::string&)>& describe_failure = {});
// s from rank `root` to every rank of comm
void broadcast_string(std::string& s, int root, MPI_Comm comm);

class CollectiveFile {
public:
  CollectiveFile(const std::string& path, MPI_Comm comm); // creates path (must not exist)
  CollectiveFile(const CollectiveFile&) = delete;
  CollectiveFile& operator=(const CollectiveFile&) = delete;
  ~CollectiveFile(); // closes the file if close() was not reached (collective)

  // A (rows, cols) dataset (rows = 0: one-dimensional, cols values). This rank writes columns
  // [col_begin, col_begin + col_count) of every row; row r's block starts at data + r * stride.
  void write_columns(const std::string& name, std::uint64_t rows, std::uint64_t cols,
                     std::uint64_t col_begin, std::uint64_t col_count, const double* data,
                     std::uint64_t stride, const About& about);
  void write_columns(const std::string& name, std::uint64_t rows, std::uint64_t cols,
                     std::uint64_t col_begin, std::uint64_t col_count, const std::uint8_t* data,
                     std::uint64_t stride, const About& about);
  void write_columns(const std::string& name, std::uint64_t cols, std::uint64_t col_begin,
                     std::uint64_t col_count, const std::int32_t* data,
                     const About& about); // one-dimensional
  // A (rows, cols) dataset of which this rank writes rows [row_begin, row_begin + row_count),
  // contiguous at data (row_count * cols values), e.g. the (N, 3) positions of its own nodes.
  void write_rows(const std::string& name, std::uint64_t rows, std::uint64_t cols,
                  std::uint64_t row_begin, std::uint64_t row_count, const double* data,
                  const About& about);
  void close();
  // what each dataset written so far holds, in the order written
  const std::vector<std::pair<std::string, About>>& described() const { return described_; }

private:
  void write_any(const std::string& name, std::uint64_t rows, std::uint64_t cols,
                 std::uint64_t col_begin, std::uint64_t col_count, std::int64_t type,
                 const void* data, std::uint64_t stride, const About& about);
  // dataset of nd (1 or 2) dimensions fdims; this rank writes the block start/count of it from
  // a memory array of dimensions mdims (its block at the origin); count all zero: nothing
  void write_block(const std::string& name, int nd, const std::uint64_t* fdims,
                   const std::uint64_t* start, const std::uint64_t* count,
                   const std::uint64_t* mdims, bool empty, std::int64_t type, const void* data);
  void agree(const std::string& what); // collective: throws on every rank if any rank failed
  MPI_Comm comm_;
  std::int64_t id_ = -1, dxpl_ = -1;
  std::string path_, error_;
  std::vector<std::pair<std::string, About>> described_;
};

} // namespace periscale::h5
