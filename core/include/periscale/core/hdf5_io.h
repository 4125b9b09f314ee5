#pragma once
// Minimal RAII layer over the HDF5 C API (the OpenMPI build Debian's deal.II links, used
// serially), plus the field writer: dataset /realizations with shape (n, nx[, ny[, nz]]), C
// order, and XDMF for ParaView. Files are written under a temporary name and renamed when
// complete, so a killed run never leaves a result file that looks complete.

#include <array>
#include <cstdint>
#include <functional>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace periscale::h5 {

// What a dataset holds, stored with it as the string attributes "units" and "description", so
// that every file explains itself (docs/outputs.md lists every file and dataset). units:
// UDUNITS-style symbols ("m", "s", "m/s", "Pa", "kg", "kg/m^3"); "1" for a pure number, an
// index, an id or a 0/1 flag (the description says which). description: what the values are
// and, for more than one axis, what each axis runs over. Neither may be empty.
struct About {
  std::string units;
  std::string description;
};

class File {
public:
  // Builds the file in memory; commit() writes it to a unique temporary name next to `path`
  // (pid + random), syncs and renames it. Without commit() nothing reaches the disk.
  static File create(const std::string& path);
  static File open_read(const std::string& path);
  // An HDF5 file already on disk (e.g. written collectively with MPI-IO under a temporary name),
  // opened read-write to add to it; commit() closes it, syncs it and renames it to `path`.
  // Without commit() the destructor removes it.
  static File open_for_commit(const std::string& file_on_disk, const std::string& path);
  File(File&&) noexcept;
  File& operator=(File&&) = delete;
  ~File(); // without commit(): closes and removes the temporary file
  // Refuses (std::logic_error) a file with a dataset that has no units or description.
  void commit();

  // Each dataset is written with what it holds (units, description: see About).
  void write(const std::string& dataset, const std::vector<std::uint64_t>& shape,
             const double* data, const About& about);
  void write(const std::string& dataset, const std::vector<std::uint64_t>& shape,
             const std::int32_t* data, const About& about);
  void write(const std::string& dataset, const std::vector<std::uint64_t>& shape,
             const std::uint8_t* data, const About& about);
  void write(const std::string& dataset, const std::vector<std::uint64_t>& shape, const float* data,
             const About& about);
  void write(const std::string& dataset, const std::vector<double>& v, const About& about) {
    write(dataset, {v.size()}, v.data(), about);
  }
  // units and description of a dataset already in the file (e.g. one written collectively)
  void describe(const std::string& dataset, const About& about);
  // Columns [col_begin, col_begin + col_count) of every row of a rows x cols double dataset,
  // row after row (rows * col_count values); the shape must be exactly (rows, cols). rows 0:
  // elements [col_begin, col_begin + col_count) of a one-dimensional dataset of cols.
  std::vector<double> read_column_block(const std::string& dataset, std::uint64_t rows,
                                        std::uint64_t cols, std::uint64_t col_begin,
                                        std::uint64_t col_count) const;
  // the same for a dataset of bytes
  std::vector<std::uint8_t> read_byte_column_block(const std::string& dataset, std::uint64_t rows,
                                                   std::uint64_t cols, std::uint64_t col_begin,
                                                   std::uint64_t col_count) const;
  // `dataset` of shape (n, item_shape...) made of the n double datasets `sources` of this file,
  // without copying them (an HDF5 virtual dataset).
  void write_virtual_stack(const std::string& dataset, const std::vector<std::string>& sources,
                           const std::vector<std::uint64_t>& item_shape, const About& about);
  std::vector<double> read_doubles(const std::string& dataset,
                                   std::vector<std::uint64_t>* shape = nullptr) const;
  std::vector<std::uint8_t> read_bytes(const std::string& dataset) const;
  std::vector<float> read_floats(const std::string& dataset) const;
  bool exists(const std::string& object) const;
  void create_group(const std::string& group);

  // Attributes on an object ("/" for the file root).
  void attribute(const std::string& object, const std::string& name, const std::string& value);
  void attribute(const std::string& object, const std::string& name, double value);
  void attribute(const std::string& object, const std::string& name, std::int64_t value);
  void attribute(const std::string& object, const std::string& name,
                 const std::vector<double>& value);
  std::string string_attribute(const std::string& object, const std::string& name) const;
  double double_attribute(const std::string& object, const std::string& name) const;
  bool has_attribute(const std::string& object, const std::string& name) const;
  // Every dataset of the file (full paths, e.g. "/run/history_time"), in name order.
  std::vector<std::string> datasets() const;

  const std::string& path() const { return path_; }

private:
  File(std::int64_t id, std::string path, std::string tmp);
  void check_described() const;
  std::int64_t id_ = -1;
  std::string path_, tmp_;
  bool on_disk_ = false; // open_for_commit: tmp_ is a file on disk, not an in-memory image
};

// "path.tmp.<host>.<pid>.<random>": unique per process and call.
std::string unique_temporary_name(const std::string& path);
// Removes, under `folder` (recursively), the temporary files of writers that died before their
// rename (a SIGKILL during a write): those named for this host whose process no longer exists.
// Another host's temporaries are left alone. Returns the removed paths.
std::vector<std::string> remove_stale_temporaries(const std::string& folder);
// Every file this process opened with File::open_read (canonical paths): what a run used of
// an output folder's earlier contents (a resumed checkpoint, a finished realization).
std::set<std::string> files_read();
// Writes bytes under a unique temporary name, fsyncs and renames to path; on any failure
// (disk full, I/O error) the temporary file is removed and nothing appears under `path`.
void write_bytes_atomic(const std::string& path, const char* data, std::size_t size);
// Writes `content` to path atomically (temporary name, then rename).
void write_text_atomic(const std::string& path, const std::string& content);

} // namespace periscale::h5
