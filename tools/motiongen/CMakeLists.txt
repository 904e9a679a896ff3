add_executable(motiongen main.cpp)
target_link_libraries(motiongen PRIVATE gh_motion gh_cli)
