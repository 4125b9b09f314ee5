// The machine's ceilings for the bond kernel's roofline (README "Benchmarks"): measured here, not
// taken from a data sheet, because the development VM is a shared slice of an unknown clock.
//   bench_roofline [threads from OMP_NUM_THREADS] [memory_mb=3000]
// Prints, per thread count 1 .. OMP_NUM_THREADS:
//   clock_ghz          a dependent chain of integer adds (1 cycle each): the core clock
//   fma_gflops_512/256 independent fused multiply-adds in registers, 8 (AVX-512) or 4 (AVX2)
//                      doubles per instruction (2 flops per lane); the double-precision peak
//   sqrt_gops_512, div_gops_512   vsqrtpd / vdivpd throughput (lanes per second): the bond
//                      kernel needs one square root and one division per bond
//   read_gb_s, triad_gb_s  memory bandwidth: a sum over one array, and a[i] = b[i] + s c[i]
//                      (STREAM's count: 24 bytes per element, write-allocate not counted),
//                      arrays of memory_mb / 3 each, far beyond the caches
// and a JSON object on its last line. AVX-512 figures are -1 on a CPU without AVX-512F.
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace {

using clock_type = std::chrono::steady_clock;
double seconds_since(clock_type::time_point t0) {
  return std::chrono::duration<double>(clock_type::now() - t0).count();
}

// Runs f(thread) on `threads` threads at once and returns the wall time of the slowest.
template <class F> double timed_parallel(int threads, F&& f) {
  double wall = 0.;
#pragma omp parallel num_threads(threads) reduction(max : wall)
  {
#pragma omp barrier
    const auto t0 = clock_type::now();
    f(omp_get_thread_num());
    wall = seconds_since(t0);
  }
  return wall;
}

volatile std::uint64_t sink_u64;
volatile double sink_d;

std::uint64_t add_chain(std::uint64_t n) {
  std::uint64_t x = 0;
  for (std::uint64_t i = 0; i < n; ++i) asm volatile("add $1, %0" : "+r"(x)); // 1 cycle each
  return x;
}

typedef double v8 __attribute__((vector_size(64)));
typedef double v4 __attribute__((vector_size(32)));

// 12 independent accumulators: enough to hide the FMA latency (4 cycles) on two pipes
template <class V> __attribute__((always_inline)) inline double fma_loop(std::uint64_t n) {
  V acc[12];
  const V a = V{} + 0.999999, b = V{} + 1e-7;
  for (int j = 0; j < 12; ++j) acc[j] = V{} + double(j);
  for (std::uint64_t i = 0; i < n; ++i)
    for (int j = 0; j < 12; ++j) {
      acc[j] = acc[j] * a + b;
      asm volatile("" : "+v"(acc[j]));
    }
  double s = 0.;
  for (int j = 0; j < 12; ++j)
    for (std::size_t l = 0; l < sizeof(V) / 8; ++l) s += acc[j][l];
  return s;
}
__attribute__((target("avx512f,fma"))) double fma512(std::uint64_t n) {
  return fma_loop<v8>(n);
}
__attribute__((target("avx2,fma"))) double fma256(std::uint64_t n) {
  return fma_loop<v4>(n);
}

__attribute__((target("avx512f"))) double sqrt512(std::uint64_t n) {
  v8 acc[8];
  for (int j = 0; j < 8; ++j) acc[j] = v8{} + 1.5 + j;
  for (std::uint64_t i = 0; i < n; ++i)
    for (int j = 0; j < 8; ++j) {
      v8 r;
      asm volatile("vsqrtpd %1, %0" : "=v"(r) : "v"(acc[j]));
      acc[j] = r + 1.0; // keeps the operand > 1, one cheap add per square root
    }
  return acc[0][0] + acc[7][7];
}
__attribute__((target("avx512f"))) double div512(std::uint64_t n) {
  v8 acc[8];
  const v8 one = v8{} + 1.0;
  for (int j = 0; j < 8; ++j) acc[j] = v8{} + 1.5 + j;
  for (std::uint64_t i = 0; i < n; ++i)
    for (int j = 0; j < 8; ++j) {
      v8 r;
      asm volatile("vdivpd %2, %1, %0" : "=v"(r) : "v"(one), "v"(acc[j]));
      acc[j] = r + 1.0;
    }
  return acc[0][0] + acc[7][7];
}

} // namespace

int main(int argc, char** argv) {
  const int max_threads = omp_get_max_threads();
  const double memory_mb = argc > 1 ? std::atof(argv[1]) : 3000.;
  const bool avx512 = __builtin_cpu_supports("avx512f");
  const std::size_t n = std::size_t(memory_mb * 1e6 / 3. / 8.);
  std::vector<double> a(n), b(n), c(n);
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) a[i] = 1., b[i] = 2., c[i] = 3.; // first touch per thread
  std::string json = "{";
  for (int t = 1; t <= max_threads; ++t) {
    const std::uint64_t chain = 1'000'000'000, fma_n = 200'000'000, sq_n = 10'000'000;
    auto best = [](auto f) { // the fastest of 3: the others met a neighbour on the shared host
      double w = 1e300;
      for (int r = 0; r < 3; ++r) w = std::min(w, f());
      return w;
    };
    const double ghz =
        chain / best([&] { return timed_parallel(t, [&](int) { sink_u64 = add_chain(chain); }); }) /
        1e9;
    const double f512 = avx512 ? 2. * 8. * 12. * double(fma_n) * t / best([&] {
                                   return timed_parallel(t, [&](int) { sink_d = fma512(fma_n); });
                                 }) / 1e9
                               : -1.;
    const double f256 =
        2. * 4. * 12. * double(fma_n) * t /
        best([&] { return timed_parallel(t, [&](int) { sink_d = fma256(fma_n); }); }) / 1e9;
    const double sq = avx512 ? 8. * 8. * double(sq_n) * t / best([&] {
                                 return timed_parallel(t, [&](int) { sink_d = sqrt512(sq_n); });
                               }) / 1e9
                             : -1.;
    const double dv = avx512 ? 8. * 8. * double(sq_n) * t / best([&] {
                                 return timed_parallel(t, [&](int) { sink_d = div512(sq_n); });
                               }) / 1e9
                             : -1.;
    // memory: each thread its static share (the pages it touched first)
    const double rd = 8. * double(n) / best([&] {
                        return timed_parallel(t, [&](int q) {
                          const std::size_t lo = n * std::size_t(q) / std::size_t(t),
                                            hi = n * std::size_t(q + 1) / std::size_t(t);
                          double s = 0.;
#pragma omp simd reduction(+ : s)
                          for (std::size_t i = lo; i < hi; ++i) s += a[i];
                          sink_d = s;
                        });
                      }) /
                      1e9;
    const double tr = 24. * double(n) / best([&] {
                        return timed_parallel(t, [&](int q) {
                          const std::size_t lo = n * std::size_t(q) / std::size_t(t),
                                            hi = n * std::size_t(q + 1) / std::size_t(t);
                          double* __restrict A = a.data();
                          const double* __restrict B = b.data();
                          const double* __restrict C = c.data();
#pragma omp simd
                          for (std::size_t i = lo; i < hi; ++i) A[i] = B[i] + 0.5 * C[i];
                        });
                      }) /
                      1e9;
    std::printf("%d thread(s): clock %.2f GHz, FMA peak %.1f GFLOP/s (AVX-512) %.1f (AVX2), "
                "sqrt %.2f G/s, div %.2f G/s (AVX-512 lanes), read %.1f GB/s, triad %.1f GB/s\n",
                t, ghz, f512, f256, sq, dv, rd, tr);
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "%s\"threads_%d\": {\"clock_ghz\": %.3f, \"fma_gflops_512\": %.2f, "
                  "\"fma_gflops_256\": %.2f, \"sqrt_gops_512\": %.3f, \"div_gops_512\": %.3f, "
                  "\"read_gb_s\": %.2f, \"triad_gb_s\": %.2f}",
                  t > 1 ? ", " : "", t, ghz, f512, f256, sq, dv, rd, tr);
    json += buf;
  }
  std::printf("%s}\n", json.c_str());
}
