add_executable(gsview main.cpp)
target_link_libraries(gsview PRIVATE gh_view gh_cli)
