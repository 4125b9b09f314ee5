add_executable(bounds_convergence main.cc bounds_setup.cc bounds_outputs.cc)
target_link_libraries(bounds_convergence PRIVATE periscale::workflow_common
                      periscale::homogenization MPI::MPI_CXX periscale::options)
