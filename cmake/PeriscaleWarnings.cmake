# Project-wide compile options applied per target (never to third-party headers).
add_library(periscale_options INTERFACE)
add_library(periscale::options ALIAS periscale_options)
# -fno-math-errno: sqrt without errno (never read here) lets the force loops vectorize.
target_compile_options(periscale_options INTERFACE -Wall -Wextra -fno-math-errno)
if(PERISCALE_NATIVE)
  target_compile_options(periscale_options INTERFACE -march=native)
endif()
