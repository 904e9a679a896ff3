# ctest script (tests/CMakeLists.txt): the AVX2 / AVX-512 objects of the given static libraries define no
# weak symbol outside their ISA's own namespace. An inline function or template instance (std::, Eigen::) that
# such an object emits out of line is compiled with AVX, and the linker may keep that copy for the whole
# program, so a baseline caller on a CPU without AVX would crash. The kernel files avoid it by renaming Eigen's
# namespace (FID, MiniLM) or including no Eigen (splat), and keeping their helpers in the ISA's namespace.
#   cmake -DNM=<nm> -DARCHIVES=<a.a|b.a|...> -P CheckIsaObjects.cmake
string(REPLACE "|" ";" archives "${ARCHIVES}")
set(bad "")
foreach(archive ${archives})
  execute_process(COMMAND ${NM} -A -C --defined-only ${archive} OUTPUT_VARIABLE out RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${NM} failed on ${archive}")
  endif()
  string(REPLACE "\n" ";" lines "${out}")
  foreach(line ${lines})
    if(NOT line MATCHES "_avx(2|512)\\.cpp\\.o:[0-9a-f]* [WVu] (.*)$")
      continue()
    endif()
    set(symbol "${CMAKE_MATCH_2}")
    if(symbol MATCHES "::avx2::|::avx512::|EigenAvx2|EigenAvx512|EigenMiniLmAvx2|EigenMiniLmAvx512|^DW\\.ref\\.")
      continue()
    endif()
    list(APPEND bad "${line}")
  endforeach()
endforeach()
if(bad)
  list(JOIN bad "\n  " text)
  message(FATAL_ERROR "AVX objects define shared inline symbols (move them into the ISA's namespace):\n  ${text}")
endif()
message(STATUS "AVX objects of ${ARCHIVES}: every weak symbol in its ISA's namespace")
