# Project-wide compile options applied per target (never to third-party headers).
add_library(periscale_options INTERFACE)
add_library(periscale::options ALIAS periscale_options)
# -fno-math-errno: sqrt without errno (never read here) lets the force loops vectorize.
target_compile_options(periscale_options INTERFACE -Wall -Wextra -fno-math-errno)
# Target ISA of the peridynamics library: portable by default (PERISCALE_ARCH, x86-64-v2); the
# bond kernel is additionally compiled for x86-64-v3 (AVX2) and x86-64-v4 (AVX-512) and chosen at
# run time, so a binary built here runs on any x86-64-v2 CPU and still uses AVX-512 where it
# exists. PERISCALE_NATIVE=ON gives -march=native (measured earlier: it slows the random-field
# generator, so the rest of the code keeps the compiler's baseline).
add_library(periscale_native INTERFACE)
add_library(periscale::native ALIAS periscale_native)
if(PERISCALE_NATIVE)
  target_compile_options(periscale_native INTERFACE -march=native)
elseif(PERISCALE_ARCH AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  target_compile_options(periscale_native INTERFACE -march=${PERISCALE_ARCH})
endif()
