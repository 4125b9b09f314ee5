# A project outside periscale using an installed periscale (tests/CMakeLists.txt builds it
# against `cmake --install` of this build). C++ only, as a researcher's own project is: the
# package must not need the C language (it did, through MPI's C component).
cmake_minimum_required(VERSION 3.25)
project(periscale_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(periscale 0.1 REQUIRED)
foreach(t randomfields peridynamics homogenization workflow_common stochastic)
  if(NOT TARGET periscale::${t})
    message(FATAL_ERROR "find_package(periscale) did not define periscale::${t}")
  endif()
endforeach()
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE periscale::peridynamics)
