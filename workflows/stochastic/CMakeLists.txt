# Impact parameter sections (shared with workflows/impact) and the Monte Carlo study driver of
# the stochastic peridynamics workflows (paper Secs. 5.2, 6): ensembles over MPI ranks.
add_library(periscale_stochastic src/impact_parameters.cc src/problem_parameters.cc src/problem_declarations.cc src/problem_voxels.cc src/problem_ensemble.cc src/study.cc src/study_parameters.cc src/realization_file.cc
            src/case_statistics.cc src/ensemble_outputs.cc src/study_report.cc
            src/study_effective.cc src/study_effective_report.cc src/study_problem.cc)
add_library(periscale::stochastic ALIAS periscale_stochastic)
target_include_directories(periscale_stochastic PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(periscale_stochastic PROPERTIES EXPORT_NAME stochastic)
target_link_libraries(periscale_stochastic PUBLIC periscale::workflow_common periscale::peridynamics
                      MPI::MPI_CXX PRIVATE periscale::options)
periscale_pch(periscale_stochastic <deal.II/base/parameter_handler.h>)

foreach(study uncorrelated_heterogeneity density_random_field timestep_stability)
  add_executable(${study} ${study}.cc)
  target_link_libraries(${study} PRIVATE periscale::stochastic periscale::options)
endforeach()
