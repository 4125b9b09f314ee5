#pragma once
// Parallel HDF5 (the MPI-IO driver of the OpenMPI build of HDF5 that every periscale executable
// links): a file written collectively by the ranks of a communicator, e.g. a checkpoint of a
// domain decomposition (periscale::peridynamics::System::write_checkpoint). Every
// rank calls every member in the same order with the same names and shapes; each rank writes
// only its own block of columns (the nodes it owns), so nothing is gathered. Attributes and
// small datasets are added afterwards by one rank, serially (h5::File::open_for_commit).
// A failure on any rank is made known to all after each call (no rank is left waiting in a
// collective call) and surfaces as the same exception everywhere.
#include <mpi.h>

#include <cstdint>
#include <string>

namespace periscale::h5 {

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
                     std::uint64_t stride);
  void write_columns(const std::string& name, std::uint64_t rows, std::uint64_t cols,
                     std::uint64_t col_begin, std::uint64_t col_count, const std::uint8_t* data,
                     std::uint64_t stride);
  void write_columns(const std::string& name, std::uint64_t cols, std::uint64_t col_begin,
                     std::uint64_t col_count, const std::int32_t* data); // one-dimensional
  // A (rows, cols) dataset of which this rank writes rows [row_begin, row_begin + row_count),
  // contiguous at data (row_count * cols values), e.g. the (N, 3) positions of its own nodes.
  void write_rows(const std::string& name, std::uint64_t rows, std::uint64_t cols,
                  std::uint64_t row_begin, std::uint64_t row_count, const double* data);
  void close();

private:
  void write_any(const std::string& name, std::uint64_t rows, std::uint64_t cols,
                 std::uint64_t col_begin, std::uint64_t col_count, std::int64_t type,
                 const void* data, std::uint64_t stride);
  void agree(const std::string& what); // collective: throws on every rank if any rank failed
  MPI_Comm comm_;
  std::int64_t id_ = -1, dxpl_ = -1;
  std::string path_, error_;
};

} // namespace periscale::h5
