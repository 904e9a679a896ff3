add_executable(smpl2gs main.cpp)
target_link_libraries(smpl2gs PRIVATE gh_body gh_cli)
