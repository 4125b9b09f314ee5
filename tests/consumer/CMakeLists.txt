# A project outside periscale using an installed periscale (tests/CMakeLists.txt builds it
# against `cmake --install` of this build).
cmake_minimum_required(VERSION 3.25)
project(periscale_consumer LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(periscale 0.1 REQUIRED)
foreach(t randomfields peridynamics homogenization workflow_common stochastic)
  if(NOT TARGET periscale::${t})
    message(FATAL_ERROR "find_package(periscale) did not define periscale::${t}")
  endif()
endforeach()
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE periscale::peridynamics)
