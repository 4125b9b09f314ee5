// Benchmarks of the circulant-embedding generator (issue 2). Prints a human-readable line per
// figure and, as the last line, one JSON object with the figures (seconds, MB).
//   bench_randomfields [case] [repeats] [spacing_m]
//   case: 2d1000 | 2d200x100 | 3d128 | all (default all), or column: the impact column (4 x 2 x 2
//   cm, Fig. 8) at spacing_m (default 0.5 mm) with the study's default correlated field (stable,
//   alpha = 1, l_c = 3 mm; options as HeterogeneitySampler sets them): what every rank of a
//   decomposed run holds while it draws one such field (not part of all: at 0.125 mm the
//   generator's peak RSS is ~1 GB, the process's ~3 GB with the comparison FFT pass's full grid).
// Single-threaded unless OMP_NUM_THREADS says otherwise (the targets are for one core).
#include "periscale/randomfields/circulant_embedding.h"

#include <fftw3.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

using namespace periscale::randomfields;
using clk = std::chrono::steady_clock;

namespace {
double seconds_since(clk::time_point t0) {
  return std::chrono::duration<double>(clk::now() - t0).count();
}
double peak_rss_mb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;
}
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// One FFTW pass (same transform, sizes, flags) over the embedding grid, median of `repeats`.
double fft_pass_seconds(const std::array<std::size_t, 3>& m, int repeats) {
  int dims[3], rank = 0;
  std::size_t M = 1;
  for (auto x : m)
    if (x > 1) {
      dims[rank++] = static_cast<int>(x);
      M *= x;
    }
  auto* a = static_cast<fftw_complex*>(fftw_malloc(sizeof(fftw_complex) * M));
  fftw_plan p = fftw_plan_dft(rank, dims, a, a, FFTW_FORWARD, FFTW_ESTIMATE);
  for (std::size_t i = 0; i < M; ++i) a[i][0] = a[i][1] = 1e-3 * (i % 97);
  fftw_execute(p); // first touch
  std::vector<double> t;
  for (int r = 0; r < repeats; ++r) {
    auto t0 = clk::now();
    fftw_execute(p);
    t.push_back(seconds_since(t0));
  }
  fftw_destroy_plan(p);
  fftw_free(a);
  return median(t);
}

struct Result {
  std::string name;
  double s_first = 0, s_per_realization = 0, s_fft_pass = 0, s_setup = 0, tau = 0, mb = 0;
  double rss_generator_mb = 0; // peak RSS before the comparison FFT pass allocates its grid
  std::array<std::size_t, 3> m{};
  bool exact = true;
};

Result run_case(const std::string& name, const Lattice& lat, const CorrelationModel& model,
                EmbeddingOptions opt, int repeats, std::size_t batch = 0) {
  Result r;
  r.name = name;
  auto t0 = clk::now();
  GaussianFieldGenerator gen(model, lat, opt);
  std::vector<double> a(lat.size()), b(lat.size());
  gen.realization_pair(1, 0, a.data(), b.data());
  r.s_first = seconds_since(t0);
  r.s_setup = gen.info().seconds_setup;
  r.m = gen.info().m;
  r.tau = gen.info().tau;
  r.exact = gen.info().exact;
  r.mb = gen.info().bytes / 1e6;
  std::vector<double> per;
  if (batch > 0) { // many small realizations: total time for `batch` of them
    for (int k = 0; k < repeats; ++k) {
      auto t1 = clk::now();
      for (std::size_t p = 0; p < batch / 2; ++p) gen.realization_pair(7, p, a.data(), b.data());
      per.push_back(seconds_since(t1));
    }
  } else {
    for (int k = 0; k < repeats; ++k) {
      auto t1 = clk::now();
      gen.realization_pair(7, k + 1, a.data(), b.data());
      per.push_back(seconds_since(t1) / 2.); // one FFT pass -> two realizations
    }
  }
  r.s_per_realization = median(per);
  r.rss_generator_mb = peak_rss_mb();
  r.s_fft_pass = fft_pass_seconds(r.m, repeats);
  std::printf("%-10s embedding %zux%zux%zu %s tau=%.3g (%.0f MB): first realization %.4f s "
              "(setup %.4f s), %s %.4f s, FFT pass %.4f s\n",
              name.c_str(), r.m[0], r.m[1], r.m[2], r.exact ? "exact" : "approx", r.tau, r.mb,
              r.s_first, r.s_setup, batch ? "batch total" : "per further realization",
              r.s_per_realization, r.s_fft_pass);
  return r;
}
} // namespace

int main(int argc, char** argv) {
  const std::string which = argc > 1 ? argv[1] : "all";
  const int repeats = argc > 2 ? std::atoi(argv[2]) : 5;
  std::vector<Result> results;
  auto stable = [](double alpha, double lc_cells) {
    CorrelationModel shape;
    shape.family = CorrelationFamily::stable;
    shape.alpha = alpha;
    return CorrelationModel::with_correlation_length(shape, lc_cells); // spacing 1
  };
  if (which == "all" || which == "2d1000")
    results.push_back(run_case("2d1000", Lattice::make(2, {1000, 1000, 1}, {1, 1, 1}),
                               stable(1., 20.), {}, repeats));
  if (which == "all" || which == "2d200x100")
    results.push_back(run_case("2d200x100", Lattice::make(2, {200, 200, 1}, {1, 1, 1}),
                               stable(1., 20.), {}, repeats, 100));
  if (which == "all" || which == "3d128") {
    EmbeddingOptions opt;
    opt.max_bytes = 1.5e9;
    opt.allow_approximation = true;
    results.push_back(run_case("3d128", Lattice::make(3, {128, 128, 128}, {1, 1, 1}),
                               stable(1., 20.), opt, std::max(1, repeats / 2)));
  }
  if (which == "column") {
    const double h = argc > 3 ? std::atof(argv[3]) : 0.5e-3;
    if (!(h >= 1e-4 && h <= 4e-3)) {
      std::fprintf(stderr, "bench_randomfields column: spacing_m %g outside [1e-4, 4e-3]\n", h);
      return 2;
    }
    const std::size_t nx = std::size_t(std::lround(0.04 / h)),
                      ny = std::size_t(std::lround(0.02 / h));
    EmbeddingOptions opt;
    opt.allow_approximation = true;
    results.push_back(run_case("column", Lattice::make(3, {nx, ny, ny}, {h, h, h}),
                               stable(1., 3e-3), opt, std::max(1, repeats / 2)));
    std::printf("column: %zu x %zu x %zu nodes, %.1f B per node of embedding tables and work\n", nx,
                ny, ny, results.back().mb * 1e6 / double(nx * ny * ny));
  }
  std::printf("{");
  for (std::size_t i = 0; i < results.size(); ++i) {
    const Result& r = results[i];
    std::printf(
        "%s\"%s\": {\"s_first_realization\": %.6g, \"s_setup\": %.6g, "
        "\"%s\": %.6g, \"s_fft_pass\": %.6g, \"embedding\": [%zu, %zu, %zu], "
        "\"exact\": %s, \"tau\": %.6g, \"embedding_mb\": %.1f, \"peak_rss_mb_generator\": %.1f}",
        i ? ", " : "", r.name.c_str(), r.s_first, r.s_setup,
        r.name == "2d200x100" ? "s_100_realizations" : "s_per_realization", r.s_per_realization,
        r.s_fft_pass, r.m[0], r.m[1], r.m[2], r.exact ? "true" : "false", r.tau, r.mb,
        r.rss_generator_mb);
  }
  std::printf("%s\"peak_rss_mb\": %.1f}\n", results.empty() ? "" : ", ", peak_rss_mb());
}
