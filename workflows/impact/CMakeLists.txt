add_executable(impact main.cc)
target_link_libraries(impact PRIVATE periscale::stochastic periscale::peridynamics
                      periscale::options)
