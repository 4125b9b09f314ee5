#include "periscale/core/hdf5_io.h"
#include "periscale/core/xdmf.h"

#include "hdf5_detail.h"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <random>
#include <set>
#include <sstream>
#include <stdexcept>

namespace periscale::h5 {

static_assert(sizeof(hid_t) == sizeof(std::int64_t));

using detail::check;
using detail::check_id;
using detail::Closer;

File::File(std::int64_t id, std::string path, std::string tmp)
    : id_(id), path_(std::move(path)), tmp_(std::move(tmp)) {}

File::File(File&& o) noexcept
    : id_(o.id_), path_(std::move(o.path_)), tmp_(std::move(o.tmp_)), on_disk_(o.on_disk_) {
  o.id_ = -1;
  o.tmp_.clear();
}

namespace {
// This host's name as it appears in temporary names: [A-Za-z0-9-] only (a '.' would split it).
std::string host_tag() {
  char host[256] = {0};
  if (::gethostname(host, sizeof host - 1) != 0) return "host";
  std::string t;
  for (const char* c = host; *c; ++c)
    t.push_back(std::isalnum(static_cast<unsigned char>(*c)) || *c == '-' ? *c : '-');
  return t.empty() ? "host" : t;
}
} // namespace

std::string unique_temporary_name(const std::string& path) {
  // host + pid + random: two processes (or two files of one process) never share a temporary
  // file, so a failing or truncating create can never touch another writer's data; host and
  // pid say whether its writer still lives (remove_stale_temporaries).
  static std::atomic<unsigned> counter{0};
  std::random_device rd;
  char buf[64];
  std::snprintf(buf, sizeof buf, ".%ld.%08x%02x", static_cast<long>(::getpid()), rd(),
                counter.fetch_add(1) & 0xffu);
  return path + ".tmp." + host_tag() + buf;
}

std::vector<std::string> remove_stale_temporaries(const std::string& folder) {
  namespace fs = std::filesystem;
  std::vector<std::string> removed;
  const std::string here = host_tag();
  std::error_code ec;
  for (fs::recursive_directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    if (!it->is_regular_file(ec)) continue;
    const std::string name = it->path().filename().string();
    const auto at = name.rfind(".tmp.");
    if (at == std::string::npos || at == 0) continue;
    // <file>.tmp.<host>.<pid>.<hex> (or <file>.tmp.<pid>.<hex>, written before hosts were named)
    std::vector<std::string> parts;
    std::string rest = name.substr(at + 5);
    for (std::size_t a = 0, b; a <= rest.size(); a = b + 1) {
      b = rest.find('.', a);
      if (b == std::string::npos) b = rest.size();
      parts.push_back(rest.substr(a, b - a));
    }
    std::string host, pid;
    if (parts.size() == 3)
      host = parts[0], pid = parts[1];
    else if (parts.size() == 2)
      host = here, pid = parts[0];
    else
      continue;
    if (parts.back().size() != 10 ||
        parts.back().find_first_not_of("0123456789abcdef") != std::string::npos)
      continue; // not a name unique_temporary_name made
    if (host != here || pid.empty() || pid.find_first_not_of("0123456789") != std::string::npos)
      continue; // another machine's writer: whether it lives cannot be told from here
    const long p = std::strtol(pid.c_str(), nullptr, 10);
    if (p <= 0 || (::kill(static_cast<pid_t>(p), 0) == 0 || errno != ESRCH)) continue; // alive
    if (fs::remove(it->path(), ec)) removed.push_back(it->path().string());
  }
  return removed;
}

File File::create(const std::string& path) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); // errors become exceptions, not stderr noise
  // The file is built in memory (core driver, no backing store) and written to disk by
  // commit() with plain POSIX calls. A full disk or a failing write then fails one write(2),
  // cleanly, instead of leaving HDF5 with dirty cache it retries to flush at library
  // shutdown (which segfaulted inside MPI_Finalize: the OpenMPI build of HDF5 closes its files
  // from an MPI attribute callback).
  Closer fapl{check_id(H5Pcreate(H5P_FILE_ACCESS), "file access list"), H5Pclose};
  check(H5Pset_fapl_core(fapl.id, 1 << 20, 0), "core driver");
  const std::string tmp = unique_temporary_name(path);
  hid_t id = H5Fcreate(tmp.c_str(), H5F_ACC_EXCL, H5P_DEFAULT, fapl.id);
  check_id(id, "cannot create " + path + " (in memory)");
  return File(id, path, tmp);
}

namespace {
std::mutex read_mutex;
std::set<std::string>& read_paths() {
  static std::set<std::string> paths;
  return paths;
}
} // namespace

std::set<std::string> files_read() {
  std::lock_guard<std::mutex> lock(read_mutex);
  return read_paths();
}

File File::open_read(const std::string& path) {
  {
    std::error_code ec;
    const auto canonical = std::filesystem::weakly_canonical(path, ec);
    std::lock_guard<std::mutex> lock(read_mutex);
    read_paths().insert(ec ? path : canonical.string());
  }
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (id < 0) {
    std::error_code ec;
    if (!std::filesystem::exists(path, ec))
      throw std::runtime_error("HDF5 error: cannot open " + path + ": no such file");
    throw std::runtime_error("HDF5 error: cannot open " + path +
                             ": not a readable HDF5 file (truncated or corrupt?)");
  }
  return File(id, path, "");
}

File File::open_for_commit(const std::string& file, const std::string& path) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  hid_t id = H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  check_id(id, "cannot open " + file + " to complete " + path);
  File f(id, path, file);
  f.on_disk_ = true;
  return f;
}

File::~File() {
  if (id_ >= 0) H5Fclose(id_); // in memory: nothing reaches the disk without commit()
  if (on_disk_ && !tmp_.empty()) ::unlink(tmp_.c_str()); // never completed
}

void File::commit() {
  if (id_ < 0) throw std::logic_error("h5::File::commit on a closed file");
  check_described(); // (the file stays uncommitted: the destructor removes a file on disk)
  const hid_t id = id_;
  id_ = -1;
  if (on_disk_) { // close, sync, rename: the name appears only for a complete file
    auto fail = [&](const std::string& what) {
      const int err = errno;
      ::unlink(tmp_.c_str());
      tmp_.clear();
      throw std::runtime_error(what + " " + path_ + ": " + std::strerror(err) +
                               " (nothing written under that name)");
    };
    if (H5Fclose(id) < 0) {
      errno = EIO;
      fail("HDF5 error: cannot close");
    }
    const int fd = ::open(tmp_.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) fail("cannot reopen");
    if (::fsync(fd) != 0 && errno != EINVAL && errno != EROFS) {
      ::close(fd);
      fail("cannot sync");
    }
    ::close(fd);
    if (::rename(tmp_.c_str(), path_.c_str()) != 0) fail("cannot rename to");
    tmp_.clear();
    return;
  }
  std::vector<char> image;
  try {
    check(H5Fflush(id, H5F_SCOPE_GLOBAL), "flush " + path_);
    const ssize_t n = H5Fget_file_image(id, nullptr, 0);
    check(n < 0 ? -1 : 0, "file image size of " + path_);
    image.resize(static_cast<std::size_t>(n));
    check(H5Fget_file_image(id, image.data(), image.size()) < 0 ? -1 : 0, "file image of " + path_);
  } catch (...) {
    H5Fclose(id);
    throw;
  }
  check(H5Fclose(id), "close " + path_);
  write_bytes_atomic(path_, image.data(), image.size());
  tmp_.clear();
}

void write_bytes_atomic(const std::string& path, const char* data, std::size_t size) {
  const std::string tmp = unique_temporary_name(path);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error("cannot create " + tmp + ": " + std::strerror(errno));
  auto fail = [&](const std::string& what) {
    const int err = errno;
    ::close(fd);
    ::unlink(tmp.c_str());
    throw std::runtime_error(what + " " + path + ": " + std::strerror(err) +
                             " (nothing written under that name)");
  };
  std::size_t done = 0;
  while (done < size) {
    const ssize_t w = ::write(fd, data + done, size - done);
    if (w < 0) {
      if (errno == EINTR) continue;
      fail("cannot write");
    }
    done += static_cast<std::size_t>(w);
  }
  if (::fsync(fd) != 0 && errno != EINVAL && errno != EROFS) fail("cannot sync");
  if (::close(fd) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw std::runtime_error("cannot close " + tmp + ": " + std::strerror(err));
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw std::runtime_error("cannot rename " + tmp + " to " + path + ": " + std::strerror(err));
  }
}

namespace {
void write_any(hid_t file, const std::string& name, const std::vector<std::uint64_t>& shape,
               hid_t type, const void* data) {
  std::vector<hsize_t> dims(shape.begin(), shape.end());
  Closer space{check_id(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr),
                        "dataspace for " + name),
               H5Sclose};
  Closer lcpl{H5Pcreate(H5P_LINK_CREATE), H5Pclose};
  H5Pset_create_intermediate_group(lcpl.id, 1);
  Closer ds{
      check_id(H5Dcreate2(file, name.c_str(), type, space.id, lcpl.id, H5P_DEFAULT, H5P_DEFAULT),
               "create dataset " + name),
      H5Dclose};
  check(H5Dwrite(ds.id, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), "write " + name);
}
} // namespace

namespace {
void check_about(const std::string& name, const About& about) {
  if (about.units.empty() || about.description.empty())
    throw std::logic_error("HDF5 dataset " + name + " written without " +
                           (about.units.empty() ? "units" : "a description"));
}
} // namespace

void File::write_virtual_stack(const std::string& name, const std::vector<std::string>& sources,
                               const std::vector<std::uint64_t>& item_shape, const About& about) {
  check_about(name, about);
  // Virtual dataset (HDF5 >= 1.10) over datasets of this same file ("."): readers see one
  // array (n, item...) while each item stays a plain dataset that ParaView's XDMF readers open.
  std::vector<hsize_t> item(item_shape.begin(), item_shape.end()), full{sources.size()};
  full.insert(full.end(), item.begin(), item.end());
  Closer vspace{check_id(H5Screate_simple(static_cast<int>(full.size()), full.data(), nullptr),
                         "dataspace for " + name),
                H5Sclose};
  Closer sspace{check_id(H5Screate_simple(static_cast<int>(item.size()), item.data(), nullptr),
                         "dataspace for " + name),
                H5Sclose};
  Closer dcpl{H5Pcreate(H5P_DATASET_CREATE), H5Pclose};
  std::vector<hsize_t> start(full.size(), 0), count(full);
  count[0] = 1;
  for (std::size_t k = 0; k < sources.size(); ++k) {
    start[0] = k;
    check(H5Sselect_hyperslab(vspace.id, H5S_SELECT_SET, start.data(), nullptr, count.data(),
                              nullptr),
          "select " + name);
    check(H5Pset_virtual(dcpl.id, vspace.id, ".", sources[k].c_str(), sspace.id),
          "map " + sources[k] + " into " + name);
  }
  H5Sselect_all(vspace.id);
  Closer lcpl{H5Pcreate(H5P_LINK_CREATE), H5Pclose};
  H5Pset_create_intermediate_group(lcpl.id, 1);
  Closer ds{check_id(H5Dcreate2(id_, name.c_str(), H5T_NATIVE_DOUBLE, vspace.id, lcpl.id, dcpl.id,
                                H5P_DEFAULT),
                     "create virtual dataset " + name),
            H5Dclose};
  describe(name, about);
}

void File::write(const std::string& name, const std::vector<std::uint64_t>& shape,
                 const double* data, const About& about) {
  check_about(name, about);
  write_any(id_, name, shape, H5T_NATIVE_DOUBLE, data);
  describe(name, about);
}
void File::write(const std::string& name, const std::vector<std::uint64_t>& shape,
                 const std::int32_t* data, const About& about) {
  check_about(name, about);
  write_any(id_, name, shape, H5T_NATIVE_INT32, data);
  describe(name, about);
}

void File::write(const std::string& name, const std::vector<std::uint64_t>& shape,
                 const std::uint8_t* data, const About& about) {
  check_about(name, about);
  write_any(id_, name, shape, H5T_NATIVE_UINT8, data);
  describe(name, about);
}
void File::write(const std::string& name, const std::vector<std::uint64_t>& shape,
                 const float* data, const About& about) {
  check_about(name, about);
  write_any(id_, name, shape, H5T_NATIVE_FLOAT, data);
  describe(name, about);
}

namespace {
template <class T>
std::vector<T> read_block(hid_t file, const std::string& name, hid_t type, std::uint64_t rows,
                          std::uint64_t cols, std::uint64_t col_begin, std::uint64_t col_count) {
  Closer ds{check_id(H5Dopen2(file, name.c_str(), H5P_DEFAULT), "open dataset " + name), H5Dclose};
  Closer space{H5Dget_space(ds.id), H5Sclose};
  // rows 0: a one-dimensional dataset of `cols` (as CollectiveFile::write_columns writes it)
  const int rank = rows == 0 ? 1 : 2;
  hsize_t dims[2] = {0, 0};
  const bool shaped = H5Sget_simple_extent_ndims(space.id) == rank;
  if (shaped) H5Sget_simple_extent_dims(space.id, dims, nullptr);
  const bool match = shaped && (rank == 1 ? dims[0] == cols : dims[0] == rows && dims[1] == cols);
  if (!match)
    throw std::runtime_error("wrong shape of " + name + " (expected " +
                             (rank == 1 ? std::string() : std::to_string(rows) + " x ") +
                             std::to_string(cols) + ")");
  if (col_begin + col_count > cols) throw std::runtime_error("column block outside " + name);
  const hsize_t nrows = rows == 0 ? 1 : rows;
  std::vector<T> v(nrows * col_count);
  if (v.empty()) return v;
  const hsize_t start[2] = {rank == 1 ? col_begin : 0, col_begin},
                count[2] = {rank == 1 ? col_count : rows, col_count};
  check(H5Sselect_hyperslab(space.id, H5S_SELECT_SET, start, nullptr, count, nullptr),
        "select block of " + name);
  Closer mem{check_id(H5Screate_simple(rank, count, nullptr), "block dataspace for " + name),
             H5Sclose};
  check(H5Dread(ds.id, type, mem.id, space.id, H5P_DEFAULT, v.data()), "read block of " + name);
  return v;
}
} // namespace

std::vector<double> File::read_column_block(const std::string& name, std::uint64_t rows,
                                            std::uint64_t cols, std::uint64_t col_begin,
                                            std::uint64_t col_count) const {
  return read_block<double>(id_, name, H5T_NATIVE_DOUBLE, rows, cols, col_begin, col_count);
}

std::vector<std::uint8_t> File::read_byte_column_block(const std::string& name, std::uint64_t rows,
                                                       std::uint64_t cols, std::uint64_t col_begin,
                                                       std::uint64_t col_count) const {
  return read_block<std::uint8_t>(id_, name, H5T_NATIVE_UINT8, rows, cols, col_begin, col_count);
}

namespace {
template <class T> std::vector<T> read_all(hid_t file, const std::string& name, hid_t type) {
  Closer ds{check_id(H5Dopen2(file, name.c_str(), H5P_DEFAULT), "open dataset " + name), H5Dclose};
  Closer space{H5Dget_space(ds.id), H5Sclose};
  const hssize_t n = H5Sget_simple_extent_npoints(space.id);
  std::vector<T> v(static_cast<std::size_t>(n));
  check(H5Dread(ds.id, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), "read " + name);
  return v;
}
} // namespace

std::vector<std::uint8_t> File::read_bytes(const std::string& name) const {
  return read_all<std::uint8_t>(id_, name, H5T_NATIVE_UINT8);
}
std::vector<float> File::read_floats(const std::string& name) const {
  return read_all<float>(id_, name, H5T_NATIVE_FLOAT);
}
bool File::exists(const std::string& object) const {
  return H5Lexists(id_, object.c_str(), H5P_DEFAULT) > 0;
}

std::vector<double> File::read_doubles(const std::string& name,
                                       std::vector<std::uint64_t>* shape) const {
  Closer ds{check_id(H5Dopen2(id_, name.c_str(), H5P_DEFAULT), "open dataset " + name), H5Dclose};
  Closer space{H5Dget_space(ds.id), H5Sclose};
  const int rank = H5Sget_simple_extent_ndims(space.id);
  std::vector<hsize_t> dims(rank);
  H5Sget_simple_extent_dims(space.id, dims.data(), nullptr);
  std::size_t n = 1;
  for (auto d : dims) n *= d;
  std::vector<double> v(n);
  check(H5Dread(ds.id, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), "read " + name);
  if (shape) shape->assign(dims.begin(), dims.end());
  return v;
}

void File::create_group(const std::string& group) {
  Closer lcpl{H5Pcreate(H5P_LINK_CREATE), H5Pclose};
  H5Pset_create_intermediate_group(lcpl.id, 1);
  Closer g{check_id(H5Gcreate2(id_, group.c_str(), lcpl.id, H5P_DEFAULT, H5P_DEFAULT),
                    "create group " + group),
           H5Gclose};
}

namespace {
void put_attribute(hid_t file, const std::string& object, const std::string& name, hid_t type,
                   hid_t space, const void* data) {
  Closer obj{check_id(H5Oopen(file, object.c_str(), H5P_DEFAULT), "open " + object), H5Oclose};
  if (H5Aexists(obj.id, name.c_str()) > 0) H5Adelete(obj.id, name.c_str());
  Closer a{check_id(H5Acreate2(obj.id, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT),
                    "attribute " + name),
           H5Aclose};
  check(H5Awrite(a.id, type, data), "write attribute " + name);
}
} // namespace

void File::attribute(const std::string& object, const std::string& name, const std::string& v) {
  Closer type{H5Tcopy(H5T_C_S1), H5Tclose};
  H5Tset_size(type.id, std::max<std::size_t>(v.size(), 1));
  H5Tset_strpad(type.id, H5T_STR_NULLPAD);
  Closer space{H5Screate(H5S_SCALAR), H5Sclose};
  std::string padded = v.empty() ? std::string(1, '\0') : v;
  put_attribute(id_, object, name, type.id, space.id, padded.data());
}
void File::attribute(const std::string& object, const std::string& name, double v) {
  Closer space{H5Screate(H5S_SCALAR), H5Sclose};
  put_attribute(id_, object, name, H5T_NATIVE_DOUBLE, space.id, &v);
}
void File::attribute(const std::string& object, const std::string& name, std::int64_t v) {
  Closer space{H5Screate(H5S_SCALAR), H5Sclose};
  put_attribute(id_, object, name, H5T_NATIVE_INT64, space.id, &v);
}
void File::attribute(const std::string& object, const std::string& name,
                     const std::vector<double>& v) {
  hsize_t n = v.size();
  Closer space{H5Screate_simple(1, &n, nullptr), H5Sclose};
  put_attribute(id_, object, name, H5T_NATIVE_DOUBLE, space.id, v.data());
}

std::string File::string_attribute(const std::string& object, const std::string& name) const {
  Closer a{check_id(H5Aopen_by_name(id_, object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT),
                    "attribute " + name),
           H5Aclose};
  Closer type{H5Aget_type(a.id), H5Tclose};
  const std::size_t n = H5Tget_size(type.id);
  std::string s(n, '\0');
  Closer mem{H5Tcopy(H5T_C_S1), H5Tclose};
  H5Tset_size(mem.id, n);
  H5Tset_strpad(mem.id, H5T_STR_NULLPAD);
  check(H5Aread(a.id, mem.id, s.data()), "read attribute " + name);
  while (!s.empty() && s.back() == '\0') s.pop_back();
  return s;
}
double File::double_attribute(const std::string& object, const std::string& name) const {
  Closer a{check_id(H5Aopen_by_name(id_, object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT),
                    "attribute " + name),
           H5Aclose};
  double v = 0.;
  check(H5Aread(a.id, H5T_NATIVE_DOUBLE, &v), "read attribute " + name);
  return v;
}

bool File::has_attribute(const std::string& object, const std::string& name) const {
  return H5Aexists_by_name(id_, object.c_str(), name.c_str(), H5P_DEFAULT) > 0;
}

void File::describe(const std::string& dataset, const About& about) {
  check_about(dataset, about);
  attribute(dataset, "units", about.units);
  attribute(dataset, "description", about.description);
}

namespace {
herr_t collect_dataset(hid_t, const char* name, const H5O_info_t* info, void* out) {
  if (info->type == H5O_TYPE_DATASET) {
    std::string full = "/";
    full += name;
    static_cast<std::vector<std::string>*>(out)->push_back(std::move(full));
  }
  return 0;
}
} // namespace

std::vector<std::string> File::datasets() const {
  std::vector<std::string> names;
  check(H5Ovisit2(id_, H5_INDEX_NAME, H5_ITER_INC, collect_dataset, &names, H5O_INFO_BASIC),
        "list the datasets of " + path_);
  return names;
}

void File::check_described() const {
  for (const auto& d : datasets())
    for (const char* a : {"units", "description"})
      if (!has_attribute(d, a))
        throw std::logic_error("HDF5 file " + path_ + ": dataset " + d + " has no " + a +
                               " attribute (every dataset says what it holds)");
}

void write_text_atomic(const std::string& path, const std::string& content) {
  h5::write_bytes_atomic(path, content.data(), content.size());
}

} // namespace periscale::h5
