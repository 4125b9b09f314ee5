# All third-party dependencies, found once. Installed by scripts/install-deps.sh (Debian 12).
find_package(PkgConfig REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(Threads REQUIRED)

pkg_check_modules(FFTW3 REQUIRED IMPORTED_TARGET fftw3)
pkg_check_modules(GSL REQUIRED IMPORTED_TARGET gsl)

# Debian's deal.II links the OpenMPI build of HDF5; every executable must use that same one,
# so we take it by its pkg-config name (Debian: hdf5-openmpi) and never the serial build. Where
# that name does not exist (a cluster's module or spack HDF5), set PERISCALE_HDF5_PKG to its
# pkg-config name, or to empty for CMake's FindHDF5 (HDF5_ROOT or h5pcc on PATH), which must
# then find a parallel build: the one deal.II was built with.
set(PERISCALE_HDF5_PKG "hdf5-openmpi" CACHE STRING
    "pkg-config name of the MPI-parallel HDF5; empty: CMake's FindHDF5 (HDF5_ROOT)")
# Every periscale source is C++: the targets link MPI::MPI_CXX only (its libraries include the C
# ones), so a consumer's find_package(periscale) needs no C language (project(x CXX)).
find_package(MPI REQUIRED COMPONENTS C CXX)
add_library(periscale_hdf5 INTERFACE)
add_library(periscale::hdf5 ALIAS periscale_hdf5)
if(PERISCALE_HDF5_PKG)
  pkg_check_modules(HDF5_MPI IMPORTED_TARGET ${PERISCALE_HDF5_PKG})
endif()
if(HDF5_MPI_FOUND)
  set(PERISCALE_HDF5_SOURCE pkgconfig)
  target_link_libraries(periscale_hdf5 INTERFACE PkgConfig::HDF5_MPI MPI::MPI_CXX)
else()
  set(HDF5_PREFER_PARALLEL ON)
  find_package(HDF5 REQUIRED COMPONENTS C)
  if(NOT HDF5_IS_PARALLEL)
    message(FATAL_ERROR "periscale: the HDF5 found (${HDF5_C_INCLUDE_DIRS}) is a serial build; "
                        "deal.II links the MPI-parallel one, and two HDF5s must not meet in one "
                        "executable. Point HDF5_ROOT at the parallel build (or set "
                        "PERISCALE_HDF5_PKG to its pkg-config name).")
  endif()
  set(PERISCALE_HDF5_SOURCE cmake)
  target_link_libraries(periscale_hdf5 INTERFACE HDF5::HDF5 MPI::MPI_CXX)
endif()
message(STATUS "periscale: parallel HDF5 from ${PERISCALE_HDF5_SOURCE} "
               "(PERISCALE_HDF5_PKG = '${PERISCALE_HDF5_PKG}')")

# deal.II is only for homogenization/ and the workflows (parameter handling). We wrap its
# imported target so that its include directories come in as SYSTEM (no warnings from them).
# Elsewhere than Debian: -DDEAL_II_DIR=<prefix>/lib/cmake/deal.II (spack, modules).
find_package(deal.II 9.4 REQUIRED HINTS /usr/share/cmake/deal.II $ENV{DEAL_II_DIR})
add_library(periscale_dealii INTERFACE)
add_library(periscale::dealii ALIAS periscale_dealii)
target_include_directories(periscale_dealii SYSTEM INTERFACE ${DEAL_II_INCLUDE_DIRS})
# The optimized library and its full dependency list (Trilinos, PETSc, p4est, the OpenMPI
# HDF5, ...): headers reference some of them directly, so they must be on the link line.
target_link_libraries(periscale_dealii INTERFACE ${DEAL_II_LIBRARIES_RELEASE})
target_compile_definitions(periscale_dealii INTERFACE ${DEAL_II_USER_DEFINITIONS_RELEASE})

# Small dense tensor algebra (inversion, Cholesky, Loewner order) in homogenization/.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

find_package(GTest)
find_package(benchmark)

# Git revision stamped into every result file; refreshed at every build.
set(PERISCALE_GIT_REVISION_FILE ${PROJECT_BINARY_DIR}/generated/periscale_git_revision.cc)
add_custom_target(periscale_git_revision_stamp
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${PERISCALE_GIT_REVISION_FILE}
          -P ${PROJECT_SOURCE_DIR}/cmake/GitRevision.cmake
  BYPRODUCTS ${PERISCALE_GIT_REVISION_FILE}
  COMMENT "git revision stamp")
