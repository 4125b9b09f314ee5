# periscale::homogenization — apparent properties of mesoscale windows on deal.II (paper Sec. 3).
# The only library that includes deal.II headers (the window solver: src/window_*.cc).
add_library(periscale_homogenization src/microstructure.cc src/bounds.cc src/window_solver.cc
            src/window_mesh.cc src/window_loads.cc src/window_linear_solve.cc
            src/window_threads.cc src/bound_fields.cc src/permeability.cc
            src/finite_strain.cc src/finite_strain_linear.cc src/hyperelastic.cc)
add_library(periscale::homogenization ALIAS periscale_homogenization)
target_include_directories(periscale_homogenization PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(periscale_homogenization PROPERTIES EXPORT_NAME homogenization)
target_link_libraries(periscale_homogenization PUBLIC periscale::randomfields OpenMP::OpenMP_CXX MPI::MPI_CXX
                      PRIVATE periscale::dealii periscale::options Eigen3::Eigen)
periscale_pch(periscale_homogenization <deal.II/base/quadrature_lib.h> <deal.II/base/tensor.h>
  <deal.II/grid/tria.h> <deal.II/grid/grid_generator.h> <deal.II/dofs/dof_handler.h>
  <deal.II/dofs/dof_tools.h> <deal.II/fe/fe_q.h> <deal.II/fe/fe_system.h> <deal.II/fe/fe_values.h>
  <deal.II/lac/affine_constraints.h> <deal.II/lac/dynamic_sparsity_pattern.h>
  <deal.II/lac/full_matrix.h> <deal.II/lac/sparse_matrix.h> <deal.II/lac/sparsity_pattern.h>
  <deal.II/lac/sparse_direct.h> <deal.II/lac/vector.h> <deal.II/lac/trilinos_vector.h>
  <deal.II/lac/trilinos_sparse_matrix.h> <deal.II/lac/trilinos_precondition.h>)
