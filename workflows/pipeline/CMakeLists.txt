add_executable(pipeline main.cc)
target_link_libraries(pipeline PRIVATE periscale::stochastic periscale::homogenization
                      periscale::options)
