add_executable(random_fields main.cc)
target_link_libraries(random_fields PRIVATE periscale::workflow_common periscale::options)
