add_executable(impact main.cc)
target_link_libraries(impact PRIVATE periscale::workflow_common periscale::peridynamics
                      periscale::options)
