# Project-wide compile options applied per target (never to third-party headers).
add_library(periscale_options INTERFACE)
add_library(periscale::options ALIAS periscale_options)
target_compile_options(periscale_options INTERFACE -Wall -Wextra)
if(PERISCALE_NATIVE)
  target_compile_options(periscale_options INTERFACE -march=native)
endif()
