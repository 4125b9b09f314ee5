# Examples posed through the library (C++): each one program, run as its header says.
add_executable(example_pushed_bar pushed_bar/pushed_bar.cc)
target_link_libraries(example_pushed_bar PRIVATE periscale::peridynamics periscale::options)
