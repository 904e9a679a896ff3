# Every test is registered in CTest and on by default. Helpers:
#   gh_add_gtest(NAME SOURCES... LIBS ...)  a GoogleTest binary, discovered test by test
#   GH_TEST_DATA                            tests/data (committed fixtures and golden files)
#   GH_PYTHON                               the test env's interpreter (make deps: .venv) for independent readers
#   gh_add_isa_test(TARGET)                 TARGET again under each other vector ISA level (below)
include(GoogleTest)
set(GH_TEST_DATA "${CMAKE_CURRENT_SOURCE_DIR}/data")
set(GH_PYTHON "${PROJECT_SOURCE_DIR}/.venv/bin/python" CACHE FILEPATH "Python with numpy and plyfile")

# The core build (GH_CORE_ONLY, the aarch64 CI) leaves out the code these tests check (top-level CMakeLists.txt):
# image files (OpenCV, OpenEXR), Gaussian placement (CGAL), mesh I/O (OpenMesh).
if(GH_CORE_ONLY)
  set(GH_CORE_SKIPPED_TESTS io_image_test io_resize_test body_gaussians_test body_default_model_test body_mesh_io_test body_mesh_gaussians_test)
endif()

function(gh_add_gtest name)
  if(name IN_LIST GH_CORE_SKIPPED_TESTS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE "${CMAKE_CURRENT_FUNCTION_LIST_DIR}")  # scratch.h
  target_compile_definitions(${name} PRIVATE
    GH_TEST_DATA="${GH_TEST_DATA}" GH_DATA_DIR="${GH_DATA_DIR}" GH_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "GH_DATA_DIR=${GH_DATA_DIR}")
endfunction()

# The kernels of splat, eval and text run at one ISA level per process (lib/simd, GH_ISA). The discovered
# tests run at the best level of the machine (GH_CPU_ISA, cmake/GhIsa.cmake); gh_add_isa_test registers the
# whole binary once more per other level in GH_TEST_ISAS, as `<TARGET>_<level>` with GH_ISA=<level>. By default
# GH_TEST_ISAS holds the levels this machine runs (baseline alone when cross-compiling, so the aarch64 build
# runs each binary once); a level the CPU lacks may be listed on purpose (a CI runner expected to have AVX-512):
# its variants then fail loudly (simd::ActiveIsa throws) instead of silently running another level.
list(FIND GH_ISA_LEVELS "${GH_CPU_ISA}" _gh_cpu_level)
list(SUBLIST GH_ISA_LEVELS 0 ${_gh_cpu_level} _gh_below)
list(APPEND _gh_below ${GH_CPU_ISA})
set(GH_TEST_ISAS "${_gh_below}" CACHE STRING "ISA levels the kernel tests run at (GH_ISA=<level> variants)")
message(STATUS "Kernel tests run at: ${GH_TEST_ISAS} (discovered tests: ${GH_CPU_ISA})")
function(gh_add_isa_test target)
  foreach(isa ${GH_TEST_ISAS})
    if(isa STREQUAL GH_CPU_ISA)
      continue()  # the discovered tests run it
    endif()
    add_test(NAME ${target}_${isa} COMMAND ${target})
    set_tests_properties(${target}_${isa} PROPERTIES ENVIRONMENT "GH_ISA=${isa};GH_DATA_DIR=${GH_DATA_DIR}")
  endforeach()
endfunction()
# The AVX objects keep every inline function they emit in their own namespace (cmake/CheckIsaObjects.cmake).
if(GH_ISA_X86)
  add_test(NAME simd_isa_objects_keep_to_their_namespace
    COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM}
            "-DARCHIVES=$<TARGET_FILE:gh_splat>|$<TARGET_FILE:gh_eval>|$<TARGET_FILE:gh_text>"
            -P ${PROJECT_SOURCE_DIR}/cmake/CheckIsaObjects.cmake)
endif()

add_subdirectory(io)
add_subdirectory(body)
add_subdirectory(splat)
add_subdirectory(eval)
add_subdirectory(text)
if(NOT GH_CORE_ONLY)  # the tools and lib/parse are not in the core build
  add_subdirectory(cli)
  add_subdirectory(net)
  add_subdirectory(parse)
  add_subdirectory(optim)
  add_subdirectory(refine)
endif()
if(NOT GH_CORE_ONLY)
  add_subdirectory(motion)
  add_subdirectory(motion_nn)
  add_subdirectory(anim)
endif()
