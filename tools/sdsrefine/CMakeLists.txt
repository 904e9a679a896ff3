add_executable(sdsrefine main.cpp)
target_link_libraries(sdsrefine PRIVATE gh_refine gh_cli)
