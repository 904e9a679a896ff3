configure_file(version.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/cli/version.h @ONLY)
add_library(gh_cli STATIC tool.cpp)
target_include_directories(gh_cli PUBLIC ${PROJECT_SOURCE_DIR}/lib PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(gh_cli PUBLIC CLI11::CLI11 gh_io PRIVATE TBB::tbb)
