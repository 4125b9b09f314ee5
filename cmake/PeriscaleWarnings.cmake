# Project-wide compile options applied per target (never to third-party headers).
add_library(periscale_options INTERFACE)
add_library(periscale::options ALIAS periscale_options)
# -fno-math-errno: sqrt without errno (never read here) lets the force loops vectorize.
target_compile_options(periscale_options INTERFACE -Wall -Wextra -fno-math-errno)
# -march=native only where it was measured to pay: the peridynamics force loops (AVX-512:
# about 2x). The random-field generator measured slower with it (bench_randomfields 2d200x100:
# 0.111 s vs 0.072 s on this machine), so the rest of the code is built for the baseline ISA.
add_library(periscale_native INTERFACE)
add_library(periscale::native ALIAS periscale_native)
if(PERISCALE_NATIVE)
  target_compile_options(periscale_native INTERFACE -march=native)
endif()
