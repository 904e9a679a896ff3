add_executable(mesh2gs main.cpp)
target_link_libraries(mesh2gs PRIVATE gh_body gh_cli)
