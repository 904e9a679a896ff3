configure_file(version.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/cli/version.h @ONLY)
# gh_log: logging, progress and the version string, for every module (no CLI11). gh_cli: the tool harness, for
# tools only.
add_library(gh_log STATIC log.cpp)
target_include_directories(gh_log PUBLIC ${PROJECT_SOURCE_DIR}/lib PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
add_library(gh_cli STATIC tool.cpp)
target_include_directories(gh_cli PUBLIC ${PROJECT_SOURCE_DIR}/lib)
target_link_libraries(gh_cli PUBLIC CLI11::CLI11 gh_log gh_io PRIVATE TBB::tbb)
