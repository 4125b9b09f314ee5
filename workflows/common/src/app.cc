// The run around a workflow's work: its output folder (lock, stale temporaries, the files of
// this run), error reporting, progress, JSON building, data folder, plotting scripts, and the
// ensemble spread over ranks and threads. Parameter input is parameter_input.cc.
#include "periscale/workflows/app.h"
#include "periscale/workflows/spread.h"

#include "periscale/core/errors.h"
#include "periscale/core/hdf5_io.h"

#include <deal.II/base/exceptions.h>
#include <deal.II/base/utilities.h>

#include <boost/property_tree/json_parser.hpp>
#include <boost/property_tree/ptree.hpp>

#include <fcntl.h>
#include <mpi.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <ctime>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <regex>
#include <set>
#include <sstream>

#ifndef PERISCALE_SOURCE_DATA_DIR
#define PERISCALE_SOURCE_DATA_DIR ""
#endif

namespace periscale::workflows {

App::App(std::string name, std::string description)
    : name_(std::move(name)), description_(std::move(description)) {}

App::~App() {
  if (lock_fd_ >= 0) ::close(lock_fd_);
}

void App::lock_output_folder() {
  // One run per output folder: a second process writing the same result names would mix two
  // runs' files (or seeds) without any error. fcntl locks vanish with their process, so a
  // killed run never leaves a stale lock. Under MPI rank 0 holds it for all ranks.
  int initialized = 0, rank = 0;
  MPI_Initialized(&initialized);
  if (initialized) MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  std::string error;
  if (rank == 0) {
    const std::string lock =
        (output_dir_ / (lock_name ? lock_name(prm) : std::string(".periscale.lock"))).string();
    lock_fd_ = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (lock_fd_ < 0) {
      error =
          "cannot create the lock file " + lock + " of the output folder: " + std::strerror(errno);
    } else {
      struct flock fl {};
      fl.l_type = F_WRLCK;
      fl.l_whence = SEEK_SET;
      if (::fcntl(lock_fd_, F_SETLK, &fl) != 0) {
        struct flock other {};
        other.l_type = F_WRLCK;
        other.l_whence = SEEK_SET;
        ::fcntl(lock_fd_, F_GETLK, &other);
        char info[256] = {0};
        const ssize_t got = ::pread(lock_fd_, info, sizeof info - 1, 0);
        std::string who =
            got > 0 ? dealii::Utilities::trim(std::string(info, static_cast<std::size_t>(got)))
                    : "";
        error = "output folder " + output_dir_.string() + " is in use by another run (pid " +
                std::to_string(other.l_pid) + (who.empty() ? "" : ": " + who) +
                "); wait for it to finish or choose another --output";
        ::close(lock_fd_);
        lock_fd_ = -1;
      } else {
        char stamp[64];
        const std::time_t now = std::time(nullptr);
        std::strftime(stamp, sizeof stamp, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
        const std::string who =
            name_ + " pid " + std::to_string(::getpid()) + " started " + stamp + "\n";
        if (::ftruncate(lock_fd_, 0) == 0 && ::pwrite(lock_fd_, who.data(), who.size(), 0) < 0) {
          // informational only
        }
      }
    }
  }
  if (initialized) {
    int failed = error.empty() ? 0 : 1;
    MPI_Bcast(&failed, 1, MPI_INT, 0, MPI_COMM_WORLD);
    if (failed && rank != 0) error = "output folder " + output_dir_.string() + " is in use";
  }
  if (!error.empty()) throw std::runtime_error(error);
}

// deal.II's messages about JSON entries quote mangled names (<n_5frealizations>) or names cut
// at the first underscore; show the ordinary names.
std::vector<std::string> App::record_run_files() const {
  namespace fs = std::filesystem;
  std::vector<std::string> ours, foreign;
  if (output_dir_.empty()) return foreign;
  int initialized = 0, finalized = 0, rank = 0;
  MPI_Initialized(&initialized);
  MPI_Finalized(&finalized);
  if (initialized && !finalized) MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  if (finalized) { // after MPI: the launcher's rank variable says which process is rank 0
    const char* r = std::getenv("OMPI_COMM_WORLD_RANK");
    if (r && std::string(r) != "0") return foreign;
  }
  if (rank != 0) return foreign;
  const auto read = h5::files_read();
  // a file whose modification time is within 2 s before the start counts as this run's
  // (coarse file-system clocks); an earlier run's files are older than that
  const auto since = started_ - std::chrono::seconds(2);
  std::error_code ec;
  for (fs::recursive_directory_iterator it(output_dir_, ec), end; !ec && it != end;
       it.increment(ec)) {
    const fs::path rel = it->path().lexically_relative(output_dir_);
    const std::string top = rel.begin() != rel.end() ? rel.begin()->string() : "";
    if (it->is_directory(ec)) {
      if (std::find(shared_subfolders.begin(), shared_subfolders.end(), top) !=
          shared_subfolders.end())
        it.disable_recursion_pending();
      continue;
    }
    const std::string name = rel.string();
    if (!it->is_regular_file(ec) || name == "run_files.txt" ||
        (rel.filename().string().rfind(".periscale", 0) == 0 && rel.has_parent_path() == false))
      continue; // the locks
    const auto canonical = fs::weakly_canonical(it->path(), ec).string();
    const auto mtime = fs::last_write_time(it->path(), ec);
    if ((!ec && mtime >= since) || read.count(canonical) || adopted_.count(name))
      ours.push_back(name);
    else
      foreign.push_back(name);
  }
  std::sort(ours.begin(), ours.end());
  std::sort(foreign.begin(), foreign.end());
  std::string text = "# files of the " + name_ + " run that finished last in this folder\n";
  for (const auto& f : ours) text += f + "\n";
  if (!foreign.empty()) {
    text += "# not this run's (left by an earlier run; remove them if they are not wanted)\n";
    for (const auto& f : foreign) text += "# " + f + "\n";
  }
  try {
    h5::write_text_atomic((output_dir_ / "run_files.txt").string(), text);
  } catch (const std::exception& e) {
    std::cerr << "warning: " << e.what() << std::endl;
  }
  if (!foreign.empty()) {
    std::string list;
    for (std::size_t k = 0; k < foreign.size() && k < 8; ++k) list += (k ? ", " : "") + foreign[k];
    if (foreign.size() > 8) list += ", ...";
    std::cerr << "warning: " << output_dir_.string() << " holds " << foreign.size()
              << " file(s) this run did not write, left by an earlier run: " << list
              << " (listed in run_files.txt; remove them or use a fresh --output)" << std::endl;
  }
  return foreign;
}

int run_workflow(App& app, const std::function<int()>& body) {
  try {
    const int rc = body();
    if (rc == 0) app.record_run_files();
    return rc;
  } catch (const std::exception& e) {
    // one write: under mpirun the ranks' lines do not interleave
    std::cerr << app.name() + ": error: " + app.explain(e) + "\n" << std::flush;
    return 1;
  }
}

Progress::Progress(std::string stage, std::size_t total)
    : stage_(std::move(stage)), total_(total), tty_(isatty(fileno(stderr))),
      t0_(std::chrono::steady_clock::now()), last_(t0_) {
  if (!tty_) std::cerr << "[" << stage_ << "] start (" << total_ << " items)" << std::endl;
}

void Progress::update(std::size_t done) {
  const auto now = std::chrono::steady_clock::now();
  const double el = std::chrono::duration<double>(now - t0_).count();
  const double rate = el > 0 ? double(done) / el : 0.;
  const double eta = rate > 0 ? double(total_ - std::min(done, total_)) / rate : 0.;
  const double percent = total_ ? 100. * double(done) / double(total_) : 100.;
  if (tty_) {
    if (done < total_ && now - last_ < std::chrono::milliseconds(200)) return;
    last_ = now;
    std::fprintf(stderr, "\r[%s] %5.1f%%  %zu/%zu  %.2f/s  ETA %.0f s   ", stage_.c_str(), percent,
                 done, total_, rate, eta);
    return;
  }
  // batch log (no terminal): one line per 10 % step or per 5 minutes, whichever comes first
  const int decile = int(percent / 10.);
  if (done >= total_ || (decile <= last_decile_ && now - last_ < std::chrono::minutes(5))) return;
  last_decile_ = std::max(decile, last_decile_);
  last_ = now;
  std::fprintf(stderr, "[%s] %.1f%% (%zu/%zu) after %.0f s, ETA %.0f s\n", stage_.c_str(), percent,
               done, total_, el, eta);
}

void Progress::finish() {
  const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
  if (tty_) std::fprintf(stderr, "\n");
  std::cerr << "[" << stage_ << "] done in " << el << " s" << std::endl;
}

std::string json_number(double x) {
  if (!std::isfinite(x)) return "null";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.10g", x);
  return buf;
}

std::string json_string(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    switch (c) {
    case '"':
      o += "\\\"";
      break;
    case '\\':
      o += "\\\\";
      break;
    case '\n':
      o += "\\n";
      break;
    case '\t':
      o += "\\t";
      break;
    default:
      if (static_cast<unsigned char>(c) < 0x20) {
        char b[8];
        std::snprintf(b, sizeof b, "\\u%04x", c);
        o += b;
      } else
        o += c;
    }
  }
  return o + "\"";
}

std::string json_array(const std::vector<std::string>& items) {
  std::string o = "[";
  for (std::size_t i = 0; i < items.size(); ++i) o += (i ? ", " : "") + items[i];
  return o + "]";
}

std::string json_object(const std::vector<std::pair<std::string, std::string>>& m) {
  std::string o = "{";
  for (std::size_t i = 0; i < m.size(); ++i)
    o += (i ? ", " : "") + json_string(m[i].first) + ": " + m[i].second;
  return o + "}";
}

std::filesystem::path data_dir() {
  namespace fs = std::filesystem;
  std::vector<fs::path> tried;
  if (const char* env = std::getenv("PERISCALE_DATA_DIR"); env && *env) {
    if (fs::is_regular_file(fs::path(env) / "reference-values.csv")) return env;
    throw std::runtime_error(std::string("PERISCALE_DATA_DIR=") + env +
                             " holds no reference-values.csv (expected the folder "
                             "share/periscale of a periscale build or installation)");
  }
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) tried.push_back(exe.parent_path().parent_path() / "share" / "periscale");
  if (*PERISCALE_SOURCE_DATA_DIR) tried.emplace_back(PERISCALE_SOURCE_DATA_DIR);
  for (const auto& d : tried)
    if (fs::is_regular_file(d / "reference-values.csv")) return d;
  std::string list;
  for (const auto& d : tried) list += (list.empty() ? "" : ", ") + d.string();
  throw std::runtime_error("periscale's data folder (share/periscale with reference-values.csv "
                           "and the plotting scripts) not found; looked in " +
                           list + "; set PERISCALE_DATA_DIR");
}

std::string python_interpreter() {
  const char* env = std::getenv("PERISCALE_PYTHON");
  return env && *env ? env : "/usr/bin/python3";
}

namespace {
// Runs argv[0] with the arguments as they are, without a shell: a path holding quotes, $(...),
// backticks or newlines reaches the program as one argument and is never interpreted
// (test workflow.plot_paths_not_interpreted). Returns the exit status, or -1 when the program
// could not be started or ended by a signal. quiet: stdout and stderr go to /dev/null.
int run_program(const std::vector<std::string>& args, bool quiet) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (quiet) {
    posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
  }
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) return -1;
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}
} // namespace

bool run_plot_script(const std::string& script, const std::vector<std::string>& args) {
  const std::string python = python_interpreter();
  if (!std::filesystem::exists(python) ||
      run_program({python, "-c", "import matplotlib, h5py, numpy"}, true) != 0) {
    std::cerr << "warning: " << python
              << " with matplotlib/h5py/numpy not found; figures skipped "
                 "(apt-get install python3-matplotlib python3-h5py)"
              << std::endl;
    return false;
  }
  std::filesystem::path scripts;
  try {
    scripts = data_dir() / "scripts";
  } catch (const std::exception& e) {
    std::cerr << "warning: " << e.what() << "; figures skipped" << std::endl;
    return false;
  }
  std::vector<std::string> argv{python, (scripts / script).string()};
  argv.insert(argv.end(), args.begin(), args.end());
  if (run_program(argv, false) != 0) {
    std::cerr << "warning: plotting script " << script << " failed; figures may be missing"
              << std::endl;
    return false;
  }
  return true;
}

void require_distinct(const std::string& parameter, const std::vector<double>& values) {
  for (std::size_t i = 0; i < values.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (values[i] == values[j])
        throw InvalidParameter(parameter, format_double(values[i]) + " (given twice)",
                               "a list of distinct values");
}

void require_distinct(const std::string& parameter, const std::vector<std::string>& values) {
  for (std::size_t i = 0; i < values.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (values[i] == values[j])
        throw InvalidParameter(parameter, values[i] + " (given twice)",
                               "a list of distinct values");
}

void require_nonempty(const std::string& parameter, std::size_t n, const std::string& allowed) {
  if (n == 0) throw InvalidParameter(parameter, "", "at least one of " + allowed);
}

std::vector<double> parse_double_list(const std::string& s) {
  std::vector<double> v;
  for (const auto& item : dealii::Utilities::split_string_list(s, ','))
    v.push_back(dealii::Utilities::string_to_double(item));
  return v;
}

std::vector<std::string> split_list(const std::string& s) {
  return dealii::Utilities::split_string_list(s, ',');
}

// (spread.h; here, not in a file of its own, to spare the build one more ParameterHandler TU)
std::vector<double> run_spread(std::size_t jobs, std::size_t per_job, const std::string& stage,
                               const std::function<void(std::size_t, double*)>& run,
                               SpreadMode mode) {
  int rank = 0, ranks = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  std::vector<double> buf(jobs * per_job, 0.);
  std::vector<std::size_t> mine;
  for (std::size_t j = 0; j < jobs; ++j)
    if (mode == SpreadMode::all_ranks || int(j % std::size_t(ranks)) == rank) mine.push_back(j);
  Progress prog(stage, mine.size());
  std::exception_ptr failure;
  std::size_t done = 0;
  const bool on_threads = mode == SpreadMode::threads;
#pragma omp parallel for schedule(dynamic, 1) if (on_threads)
  for (std::size_t q = 0; q < mine.size(); ++q) {
    if (!on_threads && failure) continue; // one after another: stop at the first failure
    try {
      double* slot = buf.data() + mine[q] * per_job;
      run(mine[q], slot);
      // all_ranks: one copy of each job's values in the sum (rank 0's)
      if (mode == SpreadMode::all_ranks && rank != 0) std::fill_n(slot, per_job, 0.);
#pragma omp critical
      prog.update(++done);
    } catch (...) {
#pragma omp critical
      if (!failure) failure = std::current_exception();
    }
  }
  if (failure) std::rethrow_exception(failure);
  prog.finish();
  MPI_Allreduce(MPI_IN_PLACE, buf.data(), int(buf.size()), MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
  return buf;
}

} // namespace periscale::workflows
