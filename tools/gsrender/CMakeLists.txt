add_executable(gsrender main.cpp)
target_link_libraries(gsrender PRIVATE gh_splat gh_cli)
