# CLI tests of the real binaries, one CTest entry per case: cli_<tool>_<TestCase>.<test_name>. The cases come
# from the test file itself (`X_cli_test.py --list`, run here at configure time, re-run whenever the file
# changes), so the registered list cannot drift from the Python; a file that cannot list its cases stops the
# configure.
function(gh_add_cli_tests tool script)
  cmake_parse_arguments(ARG "" "TIMEOUT" "BINARIES" ${ARGN})
  set(path ${CMAKE_CURRENT_SOURCE_DIR}/${script})
  set_property(DIRECTORY APPEND PROPERTY
               CMAKE_CONFIGURE_DEPENDS ${path} ${CMAKE_CURRENT_SOURCE_DIR}/cli_main.py)
  execute_process(COMMAND ${GH_PYTHON} ${path} --list
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "tests/cli: `${GH_PYTHON} ${script} --list` failed (${rc}): ${err}"
                        "(the test env comes from `make deps`; GH_PYTHON selects another interpreter)")
  endif()
  string(REGEX MATCHALL "[^\n]+" cases "${out}")
  if(NOT cases)
    message(FATAL_ERROR "tests/cli: ${script} --list printed no test cases")
  endif()
  foreach(case ${cases})
    if(NOT case MATCHES "^[A-Za-z_][A-Za-z0-9_]*\\.test_[A-Za-z0-9_]+$")
      message(FATAL_ERROR "tests/cli: ${script} --list printed '${case}', not TestCase.test_name")
    endif()
    set(name cli_${tool}_${case})
    add_test(NAME ${name} COMMAND ${GH_PYTHON} ${path} ${ARG_BINARIES} ${case})
    set_tests_properties(${name} PROPERTIES ENVIRONMENT "GH_DATA_DIR=${GH_DATA_DIR}" TIMEOUT ${ARG_TIMEOUT})
  endforeach()
endfunction()

gh_add_cli_tests(smpl2gs smpl2gs_cli_test.py BINARIES $<TARGET_FILE:smpl2gs> TIMEOUT 300)
gh_add_cli_tests(gsrender gsrender_cli_test.py
                 BINARIES $<TARGET_FILE:gsrender> $<TARGET_FILE:smpl2gs> TIMEOUT 300)
gh_add_cli_tests(evalfid evalfid_cli_test.py BINARIES $<TARGET_FILE:evalfid> TIMEOUT 300)
gh_add_cli_tests(evalfid_clip_server evalfid_clip_server_cli_test.py
                 BINARIES $<TARGET_FILE:evalfid> $<TARGET_FILE:smpl2gs> TIMEOUT 300)
gh_add_cli_tests(partparse partparse_cli_test.py BINARIES $<TARGET_FILE:partparse> TIMEOUT 120)
gh_add_cli_tests(motiongen motiongen_cli_test.py BINARIES $<TARGET_FILE:motiongen> TIMEOUT 300)
gh_add_cli_tests(fuse fuse_cli_test.py BINARIES $<TARGET_FILE:fuse> $<TARGET_FILE:motiongen> TIMEOUT 300)
gh_add_cli_tests(sdsrefine sdsrefine_cli_test.py BINARIES $<TARGET_FILE:sdsrefine> $<TARGET_FILE:smpl2gs> TIMEOUT 300)
gh_add_cli_tests(sdsrefine_remote sdsrefine_remote_cli_test.py
                 BINARIES $<TARGET_FILE:sdsrefine> $<TARGET_FILE:smpl2gs> TIMEOUT 300)
gh_add_cli_tests(animate animate_cli_test.py
                 BINARIES $<TARGET_FILE:animate> $<TARGET_FILE:smpl2gs> TIMEOUT 300)
# make reproduce in its quick mode (scripts/reproduce.sh, about 1 min here): long, so a generous timeout, a high
# COST (CTest starts it first in a parallel run instead of leaving it for last) and a label to leave it out with
# `ctest -LE reproduce`.
gh_add_cli_tests(reproduce reproduce_test.py BINARIES ${PROJECT_BINARY_DIR} TIMEOUT 900)
set_tests_properties(cli_reproduce_Reproduce.test_quick_report cli_reproduce_Reproduce.test_missing_corpus_is_one_line
                     cli_reproduce_Reproduce.test_bad_url_and_usage cli_reproduce_Reproduce.test_guidance_and_clip_urls
                     PROPERTIES LABELS "reproduce;slow")
set_tests_properties(cli_reproduce_Reproduce.test_quick_report cli_reproduce_Reproduce.test_guidance_and_clip_urls
                     PROPERTIES COST 1000)
gh_add_cli_tests(gsview gsview_cli_test.py
                 BINARIES $<TARGET_FILE:gsview> $<TARGET_FILE:gsrender> $<TARGET_FILE:smpl2gs> TIMEOUT 300)
# make demo reduced (scripts/demo.sh with DEMO_QUICK=1: the knight and his sword, text to video, ~15 s a case):
# every tool of the pipeline, so it depends on them all being built.
gh_add_cli_tests(demo demo_test.py BINARIES ${PROJECT_BINARY_DIR} TIMEOUT 600)
set_tests_properties(cli_demo_Demo.test_quick_demo_artefacts cli_demo_Demo.test_index_loads_in_headless_chromium
                     PROPERTIES LABELS "demo;slow" COST 500)
gh_add_cli_tests(mesh2gs mesh2gs_cli_test.py BINARIES $<TARGET_FILE:mesh2gs> TIMEOUT 120)
