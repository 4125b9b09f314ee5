cmake_minimum_required(VERSION 3.25)
project(periscale VERSION 0.1.0 LANGUAGES C CXX)

# periscale: random fields -> scale-dependent homogenization bounds -> peridynamic impact ensembles.
# Dependency direction (enforced by target links):
# workflows -> {homogenization, peridynamics} -> randomfields -> core (errors, names, hashes, HDF5, XDMF).

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
# PROJECT_*_DIR, not CMAKE_*_DIR: periscale also builds inside another project (add_subdirectory)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
include(GNUInstallDirs)

option(PERISCALE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(PERISCALE_BUILD_BENCH "Build the benchmarks in bench/" ON)
# deal.II's headers take ~5 s of compiler time per source that includes them (2-core CI machine):
# precompiled once per target, they are parsed once (cmake/PeriscalePch.cmake)
option(PERISCALE_PCH "Precompile the deal.II headers of the targets that include them" ON)
option(PERISCALE_NATIVE "Compile the peridynamics library with -march=native (binaries then run only on CPUs like the build machine's)" OFF)
set(PERISCALE_ARCH "x86-64-v2" CACHE STRING
    "Target ISA of the peridynamics library when PERISCALE_NATIVE is off (the bond kernel is also built for x86-64-v3 and -v4 and chosen at run time)")

# Sanitizer build (CI runs one): e.g. -DPERISCALE_SANITIZE=address,undefined. Applies to every
# periscale target; UBSan findings abort (no recovery), so a test with one fails.
set(PERISCALE_SANITIZE "" CACHE STRING "Comma-separated -fsanitize= list (address,undefined,thread); empty: none")
if(PERISCALE_SANITIZE)
  add_compile_options(-fsanitize=${PERISCALE_SANITIZE} -fno-sanitize-recover=all
                      -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=${PERISCALE_SANITIZE})
endif()

include(cmake/PeriscaleDependencies.cmake)
include(cmake/PeriscaleWarnings.cmake)
include(cmake/PeriscalePch.cmake)

add_subdirectory(core)
add_subdirectory(randomfields)
add_subdirectory(peridynamics)
add_subdirectory(homogenization)
add_subdirectory(workflows)
add_subdirectory(examples)

# Install rules, exported targets periscale::*, periscaleConfig.cmake, share/periscale data.
include(cmake/PeriscaleInstall.cmake)

if(PERISCALE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(PERISCALE_BUILD_BENCH)
  add_subdirectory(bench)
endif()
