add_executable(partparse main.cpp)
target_link_libraries(partparse PRIVATE gh_parse gh_cli)
