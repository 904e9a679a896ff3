# libFuzzer harnesses for the NPZ and PLY readers. Configure with clang and -DGH_BUILD_FUZZ=ON (make fuzz).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "GH_BUILD_FUZZ needs clang (CC=clang CXX=clang++); make fuzz sets it")
endif()
foreach(target npz_fuzz ply_fuzz)
  add_executable(${target} ${target}.cpp)
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(${target} PRIVATE gh_io)
endforeach()
# The library itself is instrumented for coverage feedback too.
target_compile_options(gh_io PRIVATE -fsanitize=fuzzer-no-link,address,undefined)
