# Installation: libraries, headers, workflows and data, with exported targets so that another
# project can use periscale by
#   find_package(periscale REQUIRED)
#   target_link_libraries(app PRIVATE periscale::peridynamics)
# Targets: periscale::randomfields, ::peridynamics, ::homogenization, ::workflow_common,
# ::stochastic (plus the interface targets they link: options, native, hdf5, dealii).
include(CMakePackageConfigHelpers)

# Data found at run time relative to the executable (<bin>/../share/periscale), so the build
# tree gets the same layout as an installed tree: reference-values.csv, the figure scripts and
# the Python package they use (scripts/periscale: `import periscale` with that folder on
# PYTHONPATH).
set(PERISCALE_DATA_BUILD_DIR ${PROJECT_BINARY_DIR}/share/periscale)
configure_file(${PROJECT_SOURCE_DIR}/workflows/stochastic/data/reference-values.csv
               ${PERISCALE_DATA_BUILD_DIR}/reference-values.csv COPYONLY)
file(GLOB _periscale_scripts CONFIGURE_DEPENDS RELATIVE ${PROJECT_SOURCE_DIR}/scripts
     ${PROJECT_SOURCE_DIR}/scripts/*.py ${PROJECT_SOURCE_DIR}/scripts/periscale/*.py)
foreach(script ${_periscale_scripts})
  configure_file(${PROJECT_SOURCE_DIR}/scripts/${script} ${PERISCALE_DATA_BUILD_DIR}/scripts/${script}
                 COPYONLY)
endforeach()

set(PERISCALE_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/periscale)
install(TARGETS periscale_core periscale_randomfields periscale_peridynamics periscale_homogenization
                periscale_workflow_common periscale_stochastic
                periscale_options periscale_native periscale_hdf5 periscale_dealii
        EXPORT periscaleTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
foreach(dir core/include randomfields/include peridynamics/include homogenization/include
            workflows/common/include workflows/stochastic/include)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/${dir}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endforeach()
install(TARGETS random_fields bounds_convergence permeability_bounds finite_strain_bounds pipeline impact uncorrelated_heterogeneity
                density_random_field timestep_stability
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${PERISCALE_DATA_BUILD_DIR}/ DESTINATION ${CMAKE_INSTALL_DATADIR}/periscale)
install(FILES ${PROJECT_SOURCE_DIR}/LICENSE ${PROJECT_SOURCE_DIR}/CITATION.cff
        DESTINATION ${CMAKE_INSTALL_DOCDIR})

install(EXPORT periscaleTargets NAMESPACE periscale:: DESTINATION ${PERISCALE_CMAKE_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/periscaleConfig.cmake.in
  ${PROJECT_BINARY_DIR}/periscaleConfig.cmake INSTALL_DESTINATION ${PERISCALE_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/periscaleConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/periscaleConfig.cmake
              ${PROJECT_BINARY_DIR}/periscaleConfigVersion.cmake
        DESTINATION ${PERISCALE_CMAKE_DIR})
