add_executable(impact main.cc impact_setup.cc impact_outputs.cc impact_report.cc problem_run.cc
               problem_outputs.cc problem_ensemble.cc)
target_link_libraries(impact PRIVATE periscale::stochastic periscale::peridynamics
                      periscale::options)
periscale_pch(impact <deal.II/base/parameter_handler.h>)
