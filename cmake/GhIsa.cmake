# Per-ISA kernel builds (lib/simd/isa.h, docs/simd.md). One mechanism for every module: each kernel source
# is compiled once per instruction-set level as its own translation unit, the vector levels with per-file
# flags. No global -march and no `#pragma GCC target`: Eigen's fixed-size members change alignment (hence
# struct layout) under AVX, so only these files, which pass raw pointers and plain structs across their
# interface, see the vector flags.
#
#   gh_isa_sources(<target> BASELINE <file> [AVX2 <file>] [AVX512 <file>] [OPTIONS <flag>...])
#       adds the files to <target>; the AVX2 / AVX-512 ones only on x86-64, with GH_ISA_FLAGS_AVX2 /
#       GH_ISA_FLAGS_AVX512 (+ OPTIONS, for every file of the call).
#   GH_ISA_X86          ON when the target CPU is x86-64 (the vector levels exist)
#   GH_ISA_LEVELS       the levels built: baseline, then avx2 and avx512 on x86-64
#   GH_CPU_ISA          the best level the configure machine runs (baseline when cross-compiling)

if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set(GH_ISA_X86 ON)
  set(GH_ISA_LEVELS baseline avx2 avx512)
else()
  set(GH_ISA_X86 OFF)
  set(GH_ISA_LEVELS baseline)
endif()

# -Wno-psabi: GCC's note that 32/64-byte vector arguments change the ABI (these are internal functions).
set(GH_ISA_FLAGS_AVX2 -mavx2 -mfma -Wno-psabi)
# The uninitialized warnings come from inside GCC's AVX-512 intrinsic headers.
set(GH_ISA_FLAGS_AVX512 -mavx512f -mavx512dq -mavx512vl -mavx2 -mfma -Wno-psabi -Wno-maybe-uninitialized
    -Wno-uninitialized)

function(gh_isa_sources target)
  cmake_parse_arguments(ARG "" "BASELINE;AVX2;AVX512" "OPTIONS" ${ARGN})
  if(NOT ARG_BASELINE)
    message(FATAL_ERROR "gh_isa_sources(${target}): BASELINE <file> is required")
  endif()
  target_sources(${target} PRIVATE ${ARG_BASELINE})
  if(ARG_OPTIONS)
    set_property(SOURCE ${ARG_BASELINE} APPEND PROPERTY COMPILE_OPTIONS ${ARG_OPTIONS})
  endif()
  if(GH_ISA_X86)
    foreach(level AVX2 AVX512)
      if(ARG_${level})
        target_sources(${target} PRIVATE ${ARG_${level}})
        set_property(SOURCE ${ARG_${level}} APPEND PROPERTY COMPILE_OPTIONS ${GH_ISA_FLAGS_${level}} ${ARG_OPTIONS})
      endif()
    endforeach()
  endif()
endfunction()

# The configure machine's best level, by the library's own detection (lib/simd/isa.cpp): the tests register a
# variant per level it runs (tests/CMakeLists.txt).
if(NOT DEFINED GH_CPU_ISA)
  set(_gh_cpu_isa baseline)
  if(GH_ISA_X86 AND NOT CMAKE_CROSSCOMPILING)
    try_run(_gh_isa_run _gh_isa_compile ${CMAKE_BINARY_DIR}/gh_detect_isa ${PROJECT_SOURCE_DIR}/cmake/detect_isa.cpp
      CMAKE_FLAGS "-DINCLUDE_DIRECTORIES=${PROJECT_SOURCE_DIR}/lib"
      CXX_STANDARD 17
      RUN_OUTPUT_VARIABLE _gh_isa_out)
    if(_gh_isa_compile AND _gh_isa_run EQUAL 0)
      string(STRIP "${_gh_isa_out}" _gh_cpu_isa)
    else()
      message(WARNING "Could not detect the CPU's vector ISA; the tests assume baseline only")
    endif()
  endif()
  set(GH_CPU_ISA ${_gh_cpu_isa} CACHE STRING "Best vector ISA of the configure machine (baseline|avx2|avx512)")
endif()
message(STATUS "Vector ISA levels built: ${GH_ISA_LEVELS}; this CPU runs up to ${GH_CPU_ISA}")
