# Workflows: the only code that parses input (deal.II ParameterHandler). One folder per study.
add_library(periscale_workflow_common common/src/app.cc common/src/parameter_input.cc common/src/parameter_first_pass.cc
            common/src/parameter_messages.cc common/src/mpi_session.cc
            common/src/random_field_parameters.cc
            common/src/version.cc common/src/window_study.cc ${PERISCALE_GIT_REVISION_FILE})
add_library(periscale::workflow_common ALIAS periscale_workflow_common)
add_dependencies(periscale_workflow_common periscale_git_revision_stamp)
target_include_directories(periscale_workflow_common PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/common/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(periscale_workflow_common PROPERTIES EXPORT_NAME workflow_common)
target_link_libraries(periscale_workflow_common PUBLIC periscale::randomfields periscale::dealii
                      MPI::MPI_CXX PRIVATE OpenMP::OpenMP_CXX periscale::options periscale::hdf5 PkgConfig::FFTW3 PkgConfig::GSL
                              Eigen3::Eigen)
if(PERISCALE_NATIVE)
  set(_periscale_isa "native (-march=native)")
else()
  set(_periscale_isa "${PERISCALE_ARCH}")
endif()
target_compile_definitions(periscale_workflow_common PRIVATE
  PERISCALE_SOURCE_DATA_DIR="${PROJECT_BINARY_DIR}/share/periscale"
  PERISCALE_VERSION="${PROJECT_VERSION}"
  PERISCALE_BUILD_TYPE="${CMAKE_BUILD_TYPE}"
  PERISCALE_TARGET_ISA="${_periscale_isa}")
periscale_pch(periscale_workflow_common <deal.II/base/parameter_handler.h>)

add_subdirectory(random_fields)
add_subdirectory(stochastic)
add_subdirectory(bounds_convergence)
add_subdirectory(permeability)
add_subdirectory(finite_strain)
add_subdirectory(pipeline)
add_subdirectory(impact)
