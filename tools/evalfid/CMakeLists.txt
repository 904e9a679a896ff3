add_executable(evalfid main.cpp)
target_link_libraries(evalfid PRIVATE gh_eval gh_cli)
