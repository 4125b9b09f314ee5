#include "periscale/randomfields/circulant_embedding.h"

#include "periscale/core/errors.h"
#include "periscale/randomfields/rng.h"

#include <fftw3.h>
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <sys/mman.h>

namespace periscale::randomfields {

namespace {

// FFTW's planner is not thread-safe; executing a plan is.
std::mutex& fftw_planner_mutex() {
  static std::mutex m;
  return m;
}

constexpr std::size_t block_size = 4096; // values per random stream of white noise

} // namespace

std::size_t fast_fft_size(std::size_t n, bool even) {
  for (std::size_t m = std::max<std::size_t>(n, 1);; ++m) {
    if (even && (m % 2)) continue;
    std::size_t r = m;
    for (std::size_t p : {2, 3, 5, 7})
      while (r % p == 0) r /= p;
    if (r == 1) return m;
  }
}

namespace {} // namespace

std::string EmbeddingInfo::describe() const {
  std::ostringstream os;
  os << "embedding " << m[0] << "x" << m[1] << "x" << m[2] << " after " << growth_steps
     << " growth step(s), min eigenvalue/max = " << min_eigenvalue_relative
     << (exact ? ", exact" : ", APPROXIMATE (negative eigenvalues clipped)") << ", tau = " << tau
     << ", " << bytes / 1e6 << " MB";
  return os.str();
}

namespace {

// One batch of 1-D FFTs along an axis of a strided array: `count` lines of length n, element
// stride `stride`, line distance `dist`, done in fixed chunks of `chunk` lines so that the work
// can be spread over threads with the same arithmetic (bit-identical) for any thread count.
struct LinePass {
  int n = 1;
  std::size_t count = 0, chunk = 16;
  int stride = 1, dist = 1;
  fftw_plan full_aligned = nullptr, full_unaligned = nullptr;
  fftw_plan rem_aligned = nullptr, rem_unaligned = nullptr;
  int alignment = 0;

  void plan(fftw_complex* sample, int n_, std::size_t count_, int stride_, int dist_) {
    n = n_;
    count = count_;
    stride = stride_;
    dist = dist_;
    alignment = fftw_alignment_of(reinterpret_cast<double*>(sample));
    auto make = [&](int howmany, unsigned extra) {
      return fftw_plan_many_dft(1, &n, howmany, sample, nullptr, stride, dist, sample, nullptr,
                                stride, dist, FFTW_FORWARD, FFTW_ESTIMATE | extra);
    };
    const int full = static_cast<int>(std::min(chunk, count));
    full_aligned = make(full, 0);
    full_unaligned = make(full, FFTW_UNALIGNED);
    const int rem = static_cast<int>(count % chunk);
    if (rem && count > chunk) {
      rem_aligned = make(rem, 0);
      rem_unaligned = make(rem, FFTW_UNALIGNED);
    }
  }
  std::size_t chunks() const { return (count + chunk - 1) / chunk; }
  // Transform chunk c of the lines starting at `base` (line l starts at base + l * dist).
  void execute(fftw_complex* base, std::size_t c) const {
    fftw_complex* p = base + c * chunk * static_cast<std::size_t>(dist);
    const bool is_rem = (c + 1) * chunk > count && count > chunk;
    const bool aligned = fftw_alignment_of(reinterpret_cast<double*>(p)) == alignment;
    fftw_plan pl = is_rem ? (aligned ? rem_aligned : rem_unaligned)
                          : (aligned ? full_aligned : full_unaligned);
    fftw_execute_dft(pl, p, p);
  }
  void destroy() {
    for (fftw_plan* p : {&full_aligned, &full_unaligned, &rem_aligned, &rem_unaligned})
      if (*p) {
        fftw_destroy_plan(*p);
        *p = nullptr;
      }
  }
};

// Large buffers on transparent huge pages where the kernel offers them: first touch of fresh
// memory is the main cost of a first realization on virtual machines.
struct HugeFree {
  void operator()(void* p) const { std::free(p); }
};
using WorkBuffer = std::unique_ptr<fftw_complex[], HugeFree>;
WorkBuffer allocate_work(std::size_t n) {
  const std::size_t bytes = sizeof(fftw_complex) * n;
  constexpr std::size_t huge = std::size_t(2) << 20;
  void* p = nullptr;
  if (bytes >= huge) {
    p = std::aligned_alloc(huge, (bytes + huge - 1) / huge * huge);
    if (p) madvise(p, (bytes + huge - 1) / huge * huge, MADV_HUGEPAGE);
  } else {
    p = std::aligned_alloc(64, (bytes + 63) / 64 * 64);
  }
  if (!p) throw std::bad_alloc();
  return WorkBuffer(static_cast<fftw_complex*>(p));
}

} // namespace

// The embedding grid is treated as (d0, d1, d2) with leading size-1 axes for 1D/2D lattices.
// Pruned transform (Sec. "only the lattice corner is needed"): rows along axis 2 are generated
// and transformed one at a time in a small buffer and only their first n2 entries are kept;
// then axis 1 is transformed and only n1 of its outputs are used, then axis 0. This saves a
// quarter (2D) to a third (3D) of the work and half or more of the memory of a full FFT.
struct GaussianFieldGenerator::Impl {
  std::array<std::size_t, 3> d{1, 1, 1};  // embedding sizes, leading axes padded with 1
  std::array<std::size_t, 3> nn{1, 1, 1}; // lattice sizes in the same layout
  std::array<std::size_t, 3> h{1, 1, 1};  // half-grid sizes of the eigenvalue table
  std::size_t M = 1;
  std::vector<double> sqrt_lambda; // sqrt(max(lambda, 0) / M) on the half grid
  fftw_plan row_plan = nullptr;    // axis 2, one row, in a row buffer
  LinePass pass1, pass0;           // axis 1 (per slab), axis 0
  std::size_t work_size = 0;       // d0 * d1 * n2
  mutable std::mutex pool_mutex;
  mutable std::vector<WorkBuffer> pool;

  WorkBuffer acquire() const {
    {
      std::lock_guard<std::mutex> lock(pool_mutex);
      if (!pool.empty()) {
        WorkBuffer b = std::move(pool.back());
        pool.pop_back();
        return b;
      }
    }
    return allocate_work(work_size);
  }
  void release(WorkBuffer b) const {
    std::lock_guard<std::mutex> lock(pool_mutex);
    pool.push_back(std::move(b));
  }
  ~Impl() {
    std::lock_guard<std::mutex> lock(fftw_planner_mutex());
    if (row_plan) fftw_destroy_plan(row_plan);
    pass1.destroy();
    pass0.destroy();
  }
};

namespace {

struct EigenResult {
  std::vector<double> lambda; // half grid
  double max = 0., min = 0., sum = 0., negative_sum = 0.;
};

// Eigenvalues of the even circulant embedding of rho on an m grid (m even or 1 per axis):
// the separable DCT-I of the covariance sampled at the half-grid offsets equals the DFT of its
// even extension (FFTW REDFT00 definition).
EigenResult embedding_eigenvalues(const CorrelationModel& model, const Lattice& lat,
                                  const std::array<std::size_t, 3>& m) {
  std::array<std::size_t, 3> h;
  for (int a = 0; a < 3; ++a) h[a] = (m[a] == 1) ? 1 : m[a] / 2 + 1;
  EigenResult r;
  r.lambda.resize(h[0] * h[1] * h[2]);
  for (std::size_t i = 0; i < h[0]; ++i)
    for (std::size_t j = 0; j < h[1]; ++j)
      for (std::size_t k = 0; k < h[2]; ++k) {
        const double x = i * lat.spacing[0], y = j * lat.spacing[1], z = k * lat.spacing[2];
        r.lambda[(i * h[1] + j) * h[2] + k] = model(std::sqrt(x * x + y * y + z * z));
      }
  int dims[3], rank = 0;
  fftw_r2r_kind kinds[3];
  for (int a = 0; a < 3; ++a)
    if (m[a] > 1) {
      dims[rank] = static_cast<int>(h[a]);
      kinds[rank] = FFTW_REDFT00;
      ++rank;
    }
  if (rank > 0) {
    fftw_plan p;
    {
      std::lock_guard<std::mutex> lock(fftw_planner_mutex());
      p = fftw_plan_r2r(rank, dims, r.lambda.data(), r.lambda.data(), kinds, FFTW_ESTIMATE);
    }
    fftw_execute(p);
    std::lock_guard<std::mutex> lock(fftw_planner_mutex());
    fftw_destroy_plan(p);
  }
  r.max = -INFINITY;
  r.min = INFINITY;
  for (std::size_t i = 0; i < h[0]; ++i)
    for (std::size_t j = 0; j < h[1]; ++j)
      for (std::size_t k = 0; k < h[2]; ++k) {
        // multiplicity of this half-grid entry in the full grid
        auto mult = [&](std::size_t idx, int a) {
          return (m[a] == 1 || idx == 0 || 2 * idx == m[a]) ? 1. : 2.;
        };
        const double w = mult(i, 0) * mult(j, 1) * mult(k, 2);
        const double l = r.lambda[(i * h[1] + j) * h[2] + k];
        r.max = std::max(r.max, l);
        r.min = std::min(r.min, l);
        r.sum += w * l;
        if (l < 0) r.negative_sum += w * (-l);
      }
  return r;
}

} // namespace

GaussianFieldGenerator::GaussianFieldGenerator(const CorrelationModel& model,
                                               const Lattice& lattice,
                                               const EmbeddingOptions& options)
    : model_(model), lattice_(lattice), impl_(std::make_unique<Impl>()) {
  const auto t0 = std::chrono::steady_clock::now();
  model_.validate();
  lattice_.validate();
  require_in_range("embedding/negative_eigenvalue_tolerance", options.negative_eigenvalue_tolerance,
                   0., 1e-2);
  require_in_range("embedding/max_bytes", options.max_bytes, 0., INFINITY, true, true);
  require_in_range("embedding/max_padding_factor", options.max_padding_factor, 1., 64.);
  require_in_range("embedding/initial_padding_factor", options.initial_padding_factor, 1.,
                   options.max_padding_factor);

  std::array<std::size_t, 3> minimal{1, 1, 1}, m{1, 1, 1};
  for (int a = 0; a < 3; ++a)
    if (lattice_.n[a] > 1) {
      minimal[a] = 2 * (lattice_.n[a] - 1);
      m[a] = fast_fft_size(
          static_cast<std::size_t>(std::ceil(minimal[a] * options.initial_padding_factor)), true);
    }
  auto bytes_for = [](const std::array<std::size_t, 3>& mm) {
    double half = 1., full = 1.;
    for (std::size_t x : mm) {
      half *= (x == 1 ? 1. : x / 2 + 1.);
      full *= x;
    }
    return 8. * half + 16. * full;
  };
  auto describe_m = [](const std::array<std::size_t, 3>& mm) {
    return std::to_string(mm[0]) + "x" + std::to_string(mm[1]) + "x" + std::to_string(mm[2]);
  };
  if (bytes_for(m) > options.max_bytes)
    throw InvalidParameter("embedding/max_bytes", format_double(options.max_bytes),
                           ">= " + format_double(bytes_for(m)) + " bytes",
                           "the minimal circulant embedding " + describe_m(m) + " of lattice " +
                               lattice_.describe() + " does not fit under the memory cap");

  EigenResult eig = embedding_eigenvalues(model_, lattice_, m);
  int steps = 0;
  for (;;) {
    const bool ok = eig.min >= -options.negative_eigenvalue_tolerance * eig.max;
    if (ok) break;
    // Grow the padding by 25 % per axis (to the next fast even size) while it fits.
    std::array<std::size_t, 3> next = m;
    bool within = true;
    for (int a = 0; a < 3; ++a)
      if (m[a] > 1) {
        next[a] = fast_fft_size(static_cast<std::size_t>(std::ceil(m[a] * 1.25)), true);
        if (next[a] > options.max_padding_factor * minimal[a]) within = false;
      }
    if (!within || bytes_for(next) > options.max_bytes) {
      if (!options.allow_approximation) {
        std::ostringstream os;
        os << "no nonnegative-definite circulant embedding of " << model_.describe()
           << " on lattice " << lattice_.describe() << " within the limits: at " << describe_m(m)
           << " the smallest eigenvalue is " << eig.min / eig.max
           << " x max (tau = " << eig.negative_sum / eig.sum << "); the next size "
           << describe_m(next) << " needs " << bytes_for(next) / 1e6
           << " MB. Raise embedding/max_bytes (now " << options.max_bytes / 1e6
           << " MB) or embedding/max_padding_factor, or set embedding/allow_approximation = true";
        throw std::runtime_error(os.str());
      }
      break;
    }
    m = next;
    ++steps;
    eig = embedding_eigenvalues(model_, lattice_, m);
  }

  Impl& I = *impl_;
  info_.m = m;
  info_.growth_steps = steps;
  info_.min_eigenvalue_relative = eig.min / eig.max;
  info_.exact = eig.min >= -options.negative_eigenvalue_tolerance * eig.max;
  info_.tau = info_.exact ? 0. : eig.negative_sum / eig.sum;
  info_.bytes = bytes_for(m);
  // Internal layout (d0, d1, d2): the active axes right-aligned, leading axes of size 1.
  {
    int r = 0;
    std::array<std::size_t, 3> dm{1, 1, 1}, dn{1, 1, 1}, dh{1, 1, 1};
    for (int a = 0; a < 3; ++a)
      if (m[a] > 1) {
        dm[r] = m[a];
        dn[r] = lattice_.n[a];
        dh[r] = m[a] / 2 + 1;
        ++r;
      }
    for (int a = 0; a < 3; ++a) {
      const int src = a - (3 - r);
      I.d[a] = src >= 0 ? dm[src] : 1;
      I.nn[a] = src >= 0 ? dn[src] : 1;
      I.h[a] = src >= 0 ? dh[src] : 1;
    }
  }
  I.M = I.d[0] * I.d[1] * I.d[2];
  const double invM = 1. / static_cast<double>(I.M);
  for (double& l : eig.lambda) l = std::sqrt(std::max(l, 0.) * invM); // clip, scale (in place)
  I.sqrt_lambda = std::move(eig.lambda);

  I.work_size = I.d[0] * I.d[1] * I.nn[2];
  info_.bytes = 8. * I.sqrt_lambda.size() + 16. * I.work_size;
  {
    WorkBuffer sample = allocate_work(std::max<std::size_t>(I.work_size, I.d[2]));
    std::lock_guard<std::mutex> lock(fftw_planner_mutex());
    // FFTW_ESTIMATE: planning in microseconds without touching the arrays, and the same plan
    // (hence bit-identical output) on every run.
    if (I.d[2] > 1) {
      int n2 = static_cast<int>(I.d[2]);
      I.row_plan = fftw_plan_dft_1d(n2, sample.get(), sample.get(), FFTW_FORWARD, FFTW_ESTIMATE);
    }
    const int n2 = static_cast<int>(I.nn[2]);
    if (I.d[1] > 1) // per slab i0: lines along axis 1, one per k < n2
      I.pass1.plan(sample.get(), static_cast<int>(I.d[1]), I.nn[2], n2, 1);
    if (I.d[0] > 1) // per j < n1: lines along axis 0, one per k < n2
      I.pass0.plan(sample.get(), static_cast<int>(I.d[0]), I.nn[2], static_cast<int>(I.d[1]) * n2,
                   1);
  }
  info_.seconds_setup =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

GaussianFieldGenerator::~GaussianFieldGenerator() = default;

void GaussianFieldGenerator::realization_pair(std::uint64_t seed, std::uint64_t pair, double* out0,
                                              double* out1) const {
  const Impl& I = *impl_;
  WorkBuffer buf = I.acquire();
  fftw_complex* w = buf.get(); // (d0, d1, n2)
  const std::size_t d0 = I.d[0], d1 = I.d[1], d2 = I.d[2];
  const std::size_t n0 = I.nn[0], n1 = I.nn[1], n2 = I.nn[2];
  const std::size_t h1 = I.h[1], h2 = I.h[2];
  const StandardNormal& normal = StandardNormal::instance();
  const double* sl = I.sqrt_lambda.data();
  const bool serial = omp_in_parallel();

  // Stage 1: each row (i0, i1) along axis 2 gets z = sqrt(lambda / M) (xi_1 + i xi_2) from its
  // own stream (seed, pair, row), is transformed, and its first n2 entries are kept.
#pragma omp parallel if (!serial && d0 * d1 > 16)
  {
    WorkBuffer row = allocate_work(d2);
#pragma omp for schedule(static)
    for (std::size_t r = 0; r < d0 * d1; ++r) {
      const std::size_t i0 = r / d1, i1 = r % d1;
      const std::size_t f0 = std::min(i0, d0 - i0), f1 = std::min(i1, d1 - i1);
      const double* srow = sl + (f0 * h1 + f1) * h2;
      Xoshiro256pp g(stream_key(seed, pair, r));
      fftw_complex* z = row.get();
      const std::size_t half = d2 / 2;
      for (std::size_t k = 0; k <= std::min(half, d2 - 1); ++k) {
        const double s = srow[k];
        z[k][0] = s * normal(g);
        z[k][1] = s * normal(g);
      }
      for (std::size_t k = half + 1; k < d2; ++k) {
        const double s = srow[d2 - k];
        z[k][0] = s * normal(g);
        z[k][1] = s * normal(g);
      }
      if (I.row_plan) fftw_execute_dft(I.row_plan, z, z);
      std::memcpy(w + r * n2, z, n2 * sizeof(fftw_complex));
    }
  }
  // Stage 2: axis 1 within each slab i0 (all d0 slabs: axis 0 still needs them).
  if (d1 > 1) {
    const std::size_t per = I.pass1.chunks();
#pragma omp parallel for schedule(static) if (!serial && d0 * per > 4)
    for (std::size_t t = 0; t < d0 * per; ++t) I.pass1.execute(w + (t / per) * d1 * n2, t % per);
  }
  // Stage 3: axis 0 for the kept j < n1.
  if (d0 > 1) {
    const std::size_t per = I.pass0.chunks();
#pragma omp parallel for schedule(static) if (!serial && n1 * per > 4)
    for (std::size_t t = 0; t < n1 * per; ++t) I.pass0.execute(w + (t / per) * n2, t % per);
  }
  // The lattice's n0 x n1 x n2 corner of the periodic grid: real part -> 2p, imaginary -> 2p+1.
  for (std::size_t i = 0; i < n0; ++i)
    for (std::size_t j = 0; j < n1; ++j) {
      const fftw_complex* src = w + (i * d1 + j) * n2;
      const std::size_t dst = (i * n1 + j) * n2;
      for (std::size_t k = 0; k < n2; ++k) {
        out0[dst + k] = src[k][0];
        if (out1) out1[dst + k] = src[k][1];
      }
    }
  I.release(std::move(buf));
}

std::vector<double> GaussianFieldGenerator::realization(std::uint64_t seed, std::uint64_t k) const {
  std::vector<double> a(lattice_.size()), b(lattice_.size());
  realization_pair(seed, k / 2, a.data(), b.data());
  return (k % 2 == 0) ? a : b;
}

std::vector<std::vector<double>> GaussianFieldGenerator::realizations(std::uint64_t seed,
                                                                      std::uint64_t first,
                                                                      std::size_t count) const {
  // Pairs one after another, each spread over the threads (deterministic chunking inside).
  std::vector<std::vector<double>> out(count);
  if (count == 0) return out;
  std::vector<double> a(lattice_.size()), b(lattice_.size());
  for (std::uint64_t p = first / 2; p <= (first + count - 1) / 2; ++p) {
    realization_pair(seed, p, a.data(), b.data());
    if (2 * p >= first && 2 * p < first + count) out[2 * p - first] = a;
    if (2 * p + 1 >= first && 2 * p + 1 < first + count) out[2 * p + 1 - first] = b;
  }
  return out;
}

std::vector<double> white_noise(const Lattice& lattice, std::uint64_t seed, std::uint64_t k) {
  lattice.validate();
  const std::size_t N = lattice.size();
  std::vector<double> v(N);
  const std::size_t n_blocks = (N + block_size - 1) / block_size;
  // A stream family distinct from the embedding's (the constant tags white noise).
#pragma omp parallel for schedule(static) if (!omp_in_parallel() && n_blocks > 8)
  for (std::size_t b = 0; b < n_blocks; ++b) {
    Xoshiro256pp g(stream_key(seed, 0x5748495445ull, k, b));
    const std::size_t q0 = b * block_size, q1 = std::min(N, q0 + block_size);
    fill_standard_normal(g, v.data() + q0, q1 - q0);
  }
  return v;
}

} // namespace periscale::randomfields
