# periscale::core — the foundation every library and workflow stands on: the error type that
# names a parameter (errors.h), name tables (names.h), hashes (hash.h), HDF5 files with units and
# descriptions on every dataset and atomic commits (hdf5_io.h), collective parallel-HDF5 files
# (hdf5_parallel.h: MPI-IO) and XDMF for ParaView (xdmf.h). No deal.II, no FFTW here.
add_library(periscale_core
  src/errors.cc
  src/hdf5_io.cc
  src/hdf5_parallel.cc
  src/xdmf.cc)
add_library(periscale::core ALIAS periscale_core)
target_include_directories(periscale_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(periscale_core PROPERTIES EXPORT_NAME core)
target_link_libraries(periscale_core
  PUBLIC MPI::MPI_CXX
  PRIVATE periscale::options periscale::hdf5)
