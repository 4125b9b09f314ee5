add_executable(bench_randomfields bench_randomfields.cc)
target_link_libraries(bench_randomfields PRIVATE periscale::randomfields periscale::options
                      PkgConfig::FFTW3)
add_executable(bench_peridynamics bench_peridynamics.cc)
target_link_libraries(bench_peridynamics PRIVATE periscale::peridynamics periscale::options)
add_executable(bench_homogenization bench_homogenization.cc)
target_link_libraries(bench_homogenization PRIVATE periscale::homogenization MPI::MPI_CXX
                      periscale::options)
add_executable(bench_neighbour_list bench_neighbour_list.cc)
target_link_libraries(bench_neighbour_list PRIVATE periscale::peridynamics periscale::options
                      periscale::native)
add_executable(bench_window_family bench_window_family.cc)
target_link_libraries(bench_window_family PRIVATE periscale::homogenization MPI::MPI_CXX
                      periscale::options)
add_executable(bench_roofline bench_roofline.cc)
target_link_libraries(bench_roofline PRIVATE periscale::options OpenMP::OpenMP_CXX)
