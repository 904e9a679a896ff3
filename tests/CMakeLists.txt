# Every test is registered in CTest and on by default. Helpers:
#   gh_add_gtest(NAME SOURCES... LIBS ...)  a GoogleTest binary, discovered test by test
#   GH_TEST_DATA                            tests/data (committed fixtures and golden files)
#   GH_PYTHON                               the test env's interpreter (make deps: .venv) for independent readers
include(GoogleTest)
set(GH_TEST_DATA "${CMAKE_CURRENT_SOURCE_DIR}/data")
set(GH_PYTHON "${PROJECT_SOURCE_DIR}/.venv/bin/python" CACHE FILEPATH "Python with numpy and plyfile")

function(gh_add_gtest name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    GH_TEST_DATA="${GH_TEST_DATA}" GH_DATA_DIR="${GH_DATA_DIR}" GH_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "GH_DATA_DIR=${GH_DATA_DIR}")
endfunction()

add_subdirectory(io)
add_subdirectory(body)
add_subdirectory(splat)
add_subdirectory(cli)
add_subdirectory(eval)
add_subdirectory(text)
add_subdirectory(parse)
add_subdirectory(optim)
add_subdirectory(refine)
if(NOT GH_CORE_ONLY)
  add_subdirectory(motion)
endif()
