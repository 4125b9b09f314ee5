# Impact parameter sections (shared with workflows/impact) and the Monte Carlo study driver of
# the stochastic peridynamics workflows (paper Secs. 5.2, 6): ensembles over MPI ranks.
add_library(periscale_stochastic src/impact_parameters.cc src/study.cc)
add_library(periscale::stochastic ALIAS periscale_stochastic)
target_include_directories(periscale_stochastic PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(periscale_stochastic PUBLIC periscale::workflow_common periscale::peridynamics
                      MPI::MPI_CXX PRIVATE periscale::options)

foreach(study uncorrelated_heterogeneity density_random_field timestep_stability)
  add_executable(${study} ${study}.cc)
  target_link_libraries(${study} PRIVATE periscale::stochastic periscale::options)
endforeach()
# The paper's tables (copied from shared/paper for side-by-side comparison in reports).
target_compile_definitions(periscale_stochastic PRIVATE
  PERISCALE_REFERENCE_VALUES="${CMAKE_CURRENT_SOURCE_DIR}/data/reference-values.csv")
