# periscale::randomfields — Gaussian random fields by circulant embedding (the only FFTW user),
# marginal transforms, statistics, field files (HDF5 + XDMF, on periscale::core). No deal.II here.
add_library(periscale_randomfields
  src/lattice.cc
  src/correlation.cc
  src/rng.cc
  src/circulant_embedding.cc
  src/marginal.cc
  src/statistics.cc
  src/field_io.cc)
add_library(periscale::randomfields ALIAS periscale_randomfields)
target_include_directories(periscale_randomfields PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(periscale_randomfields PROPERTIES EXPORT_NAME randomfields)
target_link_libraries(periscale_randomfields
  PUBLIC periscale::core OpenMP::OpenMP_CXX
  PRIVATE periscale::options PkgConfig::FFTW3 PkgConfig::GSL periscale::hdf5 MPI::MPI_CXX)
