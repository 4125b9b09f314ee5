# periscale::homogenization — apparent properties of mesoscale windows on deal.II (paper Sec. 3).
# The only library that includes deal.II headers (the window solver: src/window_*.cc).
add_library(periscale_homogenization src/microstructure.cc src/bounds.cc src/window_solver.cc
            src/window_mesh.cc src/window_loads.cc src/window_linear_solve.cc
            src/window_threads.cc src/bound_fields.cc src/permeability.cc
            src/finite_strain.cc)
add_library(periscale::homogenization ALIAS periscale_homogenization)
target_include_directories(periscale_homogenization PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(periscale_homogenization PROPERTIES EXPORT_NAME homogenization)
target_link_libraries(periscale_homogenization PUBLIC periscale::randomfields OpenMP::OpenMP_CXX MPI::MPI_CXX
                      PRIVATE periscale::dealii periscale::options Eigen3::Eigen)
