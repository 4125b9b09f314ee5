# periscale::peridynamics — bond-based peridynamic impact solver. No deal.II here.
# The bond kernel is compiled once per instruction set and chosen at run time
# (select_kernel_isa), so the library runs on any x86-64 CPU whatever the build machine.
add_library(periscale_peridynamics src/material.cc src/domain.cc src/lattice.cc src/shape.cc src/boundary_conditions.cc src/applied_loads.cc src/system.cc src/system_setup.cc src/system_time_step.cc src/system_ranks.cc src/system_contact.cc src/system_boundaries.cc src/contact.cc src/system_energies.cc src/system_checkpoint.cc src/measurements.cc src/fragments.cc
            src/heterogeneity.cc src/impact_run.cc src/impact_recorder.cc src/impact_run_checkpoint.cc src/specimen_run.cc src/effective_model.cc src/contact_list.cc src/kernel_generic.cc src/kernel_avx2.cc
            src/kernel_avx512.cc)
add_library(periscale::peridynamics ALIAS periscale_peridynamics)
target_include_directories(periscale_peridynamics PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(periscale_peridynamics PROPERTIES EXPORT_NAME peridynamics)
target_link_libraries(periscale_peridynamics PUBLIC periscale::randomfields OpenMP::OpenMP_CXX MPI::MPI_CXX
                      PRIVATE periscale::options periscale::native PkgConfig::GSL)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  # source options come after the target's, so these -march win over PERISCALE_ARCH
  set_source_files_properties(src/kernel_avx2.cc PROPERTIES COMPILE_OPTIONS "-march=x86-64-v3")
  set_source_files_properties(src/kernel_avx512.cc PROPERTIES COMPILE_OPTIONS "-march=x86-64-v4;-mprefer-vector-width=512")
endif()
