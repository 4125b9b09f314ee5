// System's checkpoints: the collective (parallel HDF5) and serial writers, the reader that
// resumes a run on any rank count, and the state checksum that guards them. With the domain
// decomposition, the one source besides it where ranks meet (the checksum's sum).
#include "periscale/peridynamics/system.h"

#include "periscale/core/hash.h"

#include "periscale/core/errors.h"
#include "periscale/core/hdf5_io.h"
#include "periscale/core/hdf5_parallel.h"
#include "periscale/peridynamics/bond_models.h"
#include "periscale/randomfields/rng.h"

#include <omp.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <limits>
#include <numeric>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <type_traits>

namespace periscale::peridynamics {

std::string previous_checkpoint_path(const std::string& path) {
  return path + ".previous";
}

namespace {
// Two generations: the last good checkpoint becomes path.previous before the new one is renamed
// into place, so a checkpoint damaged after it was written (truncated copy, disk error) falls
// back to the one before it instead of blocking every rerun.
void keep_previous_generation(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::exists(path, ec))
    std::filesystem::rename(path, previous_checkpoint_path(path), ec);
}
} // namespace

namespace {
std::string hex64(std::uint64_t v) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}
} // namespace

std::string System::state_checksum_text() const {
  const double* kin_rows[6];
  const std::vector<double>* src[6] = {&px, &py, &pz, &vx, &vy, &vz};
  for (int a = 0; a < 6; ++a) kin_rows[a] = src[a]->data() + kinematic_slot(domain_.own_begin());
  return hex64(checkpoint_checksum(kin_rows, bond_state.data(),
                                   plastic_stretch.empty() ? nullptr : plastic_stretch.data()));
}

namespace {
// What each dataset of a checkpoint holds (both writers: collective and serial)
h5::About checkpoint_about(const std::string& name) {
  if (name == "/bond_state")
    return {"1", "state of each half-bond (stencil offset k, node i): 0 intact, 1 broken, "
                 "2 absent, 3 pre-cut (bond_models.h); (K, N)"};
  if (name == "/plastic_stretch")
    return {"1", "plastic stretch of each bond, once per bond (forward stencil offset k >= K/2, "
                 "node i at row k - K/2); (K/2, N)"};
  if (name == "/load_work")
    return {"J", "work of applied load l (traction, body force) on node i since t = 0 (0 where "
                 "it does not act); (L, N)"};
  if (name == "/boundary_work")
    return {"J", "work of the boundary condition on component a (x, y, z) of node i since t = 0 "
                 "(0 where none constrains it); (3, N)"};
  const bool position = name[1] == 'p';
  return {position ? "m" : "m/s", std::string(position ? "current position " : "velocity ") +
                                      name[2] + " of each node, in node order"};
}
} // namespace

void System::write_checkpoint(const std::string& path, const std::string& sig,
                              const std::function<void(h5::File&)>& extra) const {
  require_bond_states("System::write_checkpoint");
  // With MPI running, one rank writes through MPI-IO too (MPI_COMM_SELF): straight to disk, where
  // the in-memory image (no MPI: write_checkpoint_file) holds the file twice in memory.
  int mpi = 0, finalized = 0;
  MPI_Initialized(&mpi);
  MPI_Finalized(&finalized);
  if (distributed() || (mpi && !finalized)) {
    write_checkpoint_collective(path, sig, extra, distributed() ? communicator() : MPI_COMM_SELF);
    return;
  }
  write_checkpoint_file(path, sig, extra);
}

void System::write_checkpoint_collective(const std::string& path, const std::string& sig,
                                         const std::function<void(h5::File&)>& extra,
                                         MPI_Comm comm) const {
  // Phase 1, every rank (parallel HDF5): the node arrays and the per-bond rows, each rank the
  // columns of the nodes it owns, exact there without any gather. Phase 2, rank 0 alone
  // (serially): the signature, the step and the caller's datasets, then sync and rename. A file
  // is usable only with its signature, which comes last, and appears under `path` only whole.
  int ranks = 1;
  MPI_Comm_size(comm, &ranks);
  const std::uint64_t N = size(), K = lattice_.stencil().size(), b = domain_.own_begin(),
                      n = domain_.own_end() - domain_.own_begin();
  const std::string checksum = state_checksum_text(); // collective
  h5::write_collectively(
      path, comm,
      [&](h5::CollectiveFile& f) {
        const std::size_t s = kinematic_slot(b); // the own nodes' slots: consecutive in the window
        f.write_columns("/px", 0, N, b, n, px.data() + s, 0, checkpoint_about("/px"));
        f.write_columns("/py", 0, N, b, n, py.data() + s, 0, checkpoint_about("/py"));
        f.write_columns("/pz", 0, N, b, n, pz.data() + s, 0, checkpoint_about("/pz"));
        f.write_columns("/vx", 0, N, b, n, vx.data() + s, 0, checkpoint_about("/vx"));
        f.write_columns("/vy", 0, N, b, n, vy.data() + s, 0, checkpoint_about("/vy"));
        f.write_columns("/vz", 0, N, b, n, vz.data() + s, 0, checkpoint_about("/vz"));
        // this rank's bond window holds its nodes' rows of the per-bond arrays
        f.write_columns("/bond_state", K, N, b, n, bond_state.data() + (n ? bond_slot(b, 0) : 0),
                        domain_.bond_stride(), checkpoint_about("/bond_state"));
        if (!plastic_stretch.empty())
          f.write_columns("/plastic_stretch", K / 2, N, b, n,
                          plastic_stretch.data() + (n ? bond_slot(b, 0) : 0), domain_.bond_stride(),
                          checkpoint_about("/plastic_stretch"));
        if (!boundaries_.empty()) {
          const auto w = boundary_work_rows(b, n);
          f.write_columns("/boundary_work", 3, N, b, n, w.data(), n,
                          checkpoint_about("/boundary_work"));
        }
        if (!loads_.empty()) {
          const auto w = load_work_rows(b, n);
          f.write_columns("/load_work", loads_.loads().size(), N, b, n, w.data(), n,
                          checkpoint_about("/load_work"));
        }
      },
      [&](h5::File& f) {
        f.attribute("/", "signature", sig);
        f.attribute("/", "step", static_cast<double>(step_)); // exact below 2^53
        f.attribute("/", "written_by_ranks", static_cast<std::int64_t>(ranks));
        f.attribute("/", "state_checksum", checksum);
        f.attribute("/", "kernel_isa", active_kernel_isa());
        if (extra) extra(f);
        keep_previous_generation(path);
      },
      [&](const std::string& what) {
        // MPI-IO reports no errno: say how the space compares with what the file needs
        const double need = double(N) * (6. * 8. + double(K) * (plastic_stretch.empty() ? 1. : 5.));
        std::error_code ec;
        const auto dir = std::filesystem::path(path).parent_path();
        const auto sp = std::filesystem::space(dir.empty() ? "." : dir, ec);
        std::ostringstream os;
        os << what << "; checkpoint " << path << " needs about " << need / 1e6 << " MB";
        if (!ec) os << ", its file system has " << double(sp.available) / 1e6 << " MB free";
        return os.str();
      });
}

void System::write_checkpoint_file(const std::string& path, const std::string& sig,
                                   const std::function<void(h5::File&)>& extra) const {
  const std::uint64_t N = size(), K = lattice_.stencil().size();
  auto f = h5::File::create(path);
  f.write("/px", {N}, px.data(), checkpoint_about("/px"));
  f.write("/py", {N}, py.data(), checkpoint_about("/py"));
  f.write("/pz", {N}, pz.data(), checkpoint_about("/pz"));
  f.write("/vx", {N}, vx.data(), checkpoint_about("/vx"));
  f.write("/vy", {N}, vy.data(), checkpoint_about("/vy"));
  f.write("/vz", {N}, vz.data(), checkpoint_about("/vz"));
  f.write("/bond_state", {K, N}, bond_state.data(), checkpoint_about("/bond_state"));
  if (!plastic_stretch.empty())
    f.write("/plastic_stretch", {K / 2, N}, plastic_stretch.data(),
            checkpoint_about("/plastic_stretch"));
  if (!boundaries_.empty())
    f.write("/boundary_work", {3, N}, boundary_work_rows(0, N).data(),
            checkpoint_about("/boundary_work"));
  if (!loads_.empty())
    f.write("/load_work", {loads_.loads().size(), N}, load_work_rows(0, N).data(),
            checkpoint_about("/load_work"));
  f.attribute("/", "signature", sig);
  f.attribute("/", "step", static_cast<double>(step_)); // exact below 2^53
  f.attribute("/", "written_by_ranks", std::int64_t(1));
  f.attribute("/", "state_checksum", state_checksum_text());
  f.attribute("/", "kernel_isa", active_kernel_isa());
  if (extra) extra(f);
  keep_previous_generation(path);
  f.commit();
}

bool System::read_checkpoint(const std::string& path, const std::string& sig,
                             const std::function<void(const h5::File&)>& extra) {
  const std::string candidates[2] = {path, previous_checkpoint_path(path)};
  // Under distribute() every rank reads its own part, so the ranks agree after each stage (one
  // rank's failure rejects the candidate on all, and every rank takes the same path through the
  // collective calls below). Everything is read and checked before the system changes: an
  // unusable file leaves the initial state intact, for the other candidate or a fresh start.
  auto agree = [&](std::string& why) { // true when every rank got here without an error
    int ok = why.empty() ? 1 : 0;
    ok = domain_.all(ok == 1) ? 1 : 0;
    if (!ok && why.empty()) why = "another rank could not read its part";
    return ok == 1;
  };
  for (int c = 0; c < 2; ++c) {
    const std::string& file = candidates[c];
    int present = std::filesystem::exists(file) ? 1 : 0;
    present = domain_.all(present == 1) ? 1 : 0;
    if (!present) continue;
    std::string why;
    int ours = 1;
    std::optional<h5::File> f;
    std::vector<double> own_kin[6], nps, nbw, nlw;
    std::vector<std::uint8_t> nbs;
    double step = -1.;
    const std::size_t b = domain_.own_begin();
    try {
      f.emplace(h5::File::open_read(file));
      ours = f->string_attribute("/", "signature") == sig ? 1 : 0;
    } catch (const std::exception& e) {
      why = e.what();
    }
    if (agree(why)) {
      ours = domain_.all(ours == 1) ? 1 : 0;
      if (!ours) continue; // another problem's state
      try {
        // another kernel's bits: a resume would match neither kernel's clean run
        // (test Checkpoint.WrittenByAnotherKernelIsNotResumed)
        const std::string isa =
            f->has_attribute("/", "kernel_isa") ? f->string_attribute("/", "kernel_isa") : "";
        if (isa != active_kernel_isa())
          throw std::runtime_error(
              "written by the " + (isa.empty() ? std::string("(unrecorded)") : isa) +
              " kernel, this run uses " + active_kernel_isa() +
              ": a resume would match neither kernel's clean run bit for bit" +
              (isa.empty() ? std::string()
                           : "; to resume it, run with PERISCALE_KERNEL_ISA=" + isa));
      } catch (const std::exception& e) {
        why = e.what();
      }
    }
    if (agree(why)) {
      try {
        // this rank's own nodes' positions and velocities (its halo and contact partners come
        // from their owners below, as after any step): no rank reads every node's
        const std::size_t n = size(), K = lattice_.stencil().size(),
                          m = domain_.own_end() - domain_.own_begin();
        const char* names[6] = {"/px", "/py", "/pz", "/vx", "/vy", "/vz"};
        for (int a = 0; a < 6; ++a) own_kin[a] = f->read_column_block(names[a], 0, n, b, m);
        // this rank's bond window of every row
        nbs = f->read_byte_column_block("/bond_state", K, n, domain_.bond_lo(),
                                        domain_.bond_stride());
        if (!plastic_stretch.empty())
          nps = f->read_column_block("/plastic_stretch", K / 2, n, domain_.bond_lo(),
                                     domain_.bond_stride());
        if (!boundaries_.empty()) nbw = f->read_column_block("/boundary_work", 3, n, b, m);
        if (!loads_.empty())
          nlw = f->read_column_block("/load_work", loads_.loads().size(), n, b, m);
        step = f->double_attribute("/", "step");
        if (!(step >= 0.) || step != std::floor(step)) throw std::runtime_error("bad step");
        if (!f->has_attribute("/", "state_checksum"))
          throw std::runtime_error("no state checksum (written before checkpoints had one)");
      } catch (const std::exception& e) {
        why = e.what();
      }
    }
    if (agree(why)) {
      // the state as read against the checksum written with it (a NaN or a rescaled value in
      // /vx, a flipped bit: test Checkpoint.DamagedStateFallsBackToThePreviousOne)
      const double* kin_rows[6];
      for (int a = 0; a < 6; ++a) kin_rows[a] = own_kin[a].data();
      const std::string stored = f->string_attribute("/", "state_checksum");
      const std::string got = hex64(checkpoint_checksum(
          kin_rows, nbs.data(), plastic_stretch.empty() ? nullptr : nps.data()));
      if (got != stored)
        why = "its state does not match its checksum (stored " + stored + ", read " + got +
              "): the file was changed or damaged after it was written";
    }
    // the caller's datasets (read whole, alike on every rank)
    if (agree(why) && extra) {
      try {
        extra(*f);
      } catch (const std::exception& e) {
        why = e.what();
      }
    }
    if (!agree(why)) {
      std::cerr << "warning: checkpoint " << file << " is unusable (" << why << "); "
                << (c == 0 ? "trying " + candidates[1] : std::string("starting over")) << std::endl;
      continue;
    }
    std::vector<double>* to[6] = {&px, &py, &pz, &vx, &vy, &vz};
    for (int a = 0; a < 6; ++a)
      std::copy(own_kin[a].begin(), own_kin[a].end(),
                to[a]->begin() + std::ptrdiff_t(kinematic_slot(b)));
    bond_state = std::move(nbs);
    if (!plastic_stretch.empty()) plastic_stretch = std::move(nps);
    if (!boundaries_.empty()) {
      const std::size_t m = domain_.own_end() - b;
      for (auto& e : boundaries_.entries())
        for (std::size_t a = 0; a < 3; ++a)
          if (boundaries_.conditions()[e.condition].constrained[a])
            e.work[a] = nbw[a * m + (e.node - b)];
    }
    if (!loads_.empty()) {
      const std::size_t m = domain_.own_end() - b;
      for (auto& e : loads_.entries()) e.work = nlw[e.load * m + (e.node - b)];
    }
    step_ = std::size_t(step);
    time_ = double(step_) * dt_;
    if (opt_.contact.enabled) build_contact_list(); // from the own nodes and their candidates
    if (distributed()) exchange_positions();        // halo and contact partners
    compute_forces(); // accelerations of the saved state: a deterministic function of it
    if (c == 1) std::cerr << "warning: resumed from the previous checkpoint " << file << std::endl;
    return true;
  }
  return false;
}

std::vector<double> System::load_work_rows(std::size_t b, std::size_t n) const {
  std::vector<double> w(loads_.loads().size() * n, 0.); // row l: load l on nodes b .. b + n - 1
  for (const auto& e : loads_.entries()) w[e.load * n + (e.node - b)] = e.work;
  return w;
}

std::vector<double> System::boundary_work_rows(std::size_t b, std::size_t n) const {
  std::vector<double> w(3 * n, 0.); // row a: component a of nodes b .. b + n - 1
  for (const auto& e : boundaries_.entries())
    for (std::size_t a = 0; a < 3; ++a)
      if (boundaries_.conditions()[e.condition].constrained[a]) w[a * n + (e.node - b)] = e.work[a];
  return w;
}

namespace {
// One stored value's share of the checksum: its bits mixed with its place (splitmix64), so a
// change of any value, or of where it is, changes the sum.
inline std::uint64_t mix(std::uint64_t bits, std::uint64_t place) {
  std::uint64_t z = bits + 0x9e3779b97f4a7c15ull * (place + 1);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}
} // namespace

std::uint64_t System::checkpoint_checksum(const double* const kin[6], const std::uint8_t* bonds,
                                          const double* plastic) const {
  // A sum (mod 2^64) of every value's mix with its place (row r, node i -> r N + i): integer
  // addition is exact in any order, so the threads and the ranks each add their own nodes and
  // the value is the one-rank value on any rank and thread count; it costs one pass over the
  // state in parallel (a byte-serial hash of the 165 MB paper-problem state took 0.24 s).
  const std::size_t K = lattice_.stencil().size(), N = size(), b = domain_.own_begin(),
                    n = domain_.own_end() - domain_.own_begin();
  const std::size_t rows = 6 + K + (plastic ? K / 2 : 0); // plastic stretch: once per bond
  std::uint64_t sum = 0;
#pragma omp parallel for reduction(+ : sum) schedule(static)
  for (std::size_t r = 0; r < rows; ++r) {
    std::uint64_t part = 0;
    const std::uint64_t base = std::uint64_t(r) * N + b;
    if (r < 6) {
      for (std::size_t q = 0; q < n; ++q) {
        std::uint64_t bits;
        std::memcpy(&bits, kin[r] + q, 8);
        part += mix(bits, base + q);
      }
    } else if (r < 6 + K) {
      const std::uint8_t* row = n ? bonds + bond_slot(b, r - 6) : nullptr;
      for (std::size_t q = 0; q < n; ++q) part += mix(row[q], base + q);
    } else {
      const double* row = n ? plastic + bond_slot(b, r - 6 - K) : nullptr;
      for (std::size_t q = 0; q < n; ++q) {
        std::uint64_t bits;
        std::memcpy(&bits, row + q, 8);
        part += mix(bits, base + q);
      }
    }
    sum += part;
  }
  sum = domain_.sum(sum);
  return sum;
}

} // namespace periscale::peridynamics
