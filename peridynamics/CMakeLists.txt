# periscale::peridynamics — bond-based peridynamic impact solver. No deal.II here.
add_library(periscale_peridynamics src/material.cc src/system.cc src/measurements.cc
            src/heterogeneity.cc src/impact_run.cc)
add_library(periscale::peridynamics ALIAS periscale_peridynamics)
target_include_directories(periscale_peridynamics PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(periscale_peridynamics PUBLIC periscale::randomfields OpenMP::OpenMP_CXX
                      PRIVATE periscale::options periscale::native)
