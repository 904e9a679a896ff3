gh_add_gtest(parse_rule_parser_test SOURCES rule_parser_test.cpp LIBS gh_parse nlohmann_json::nlohmann_json)
gh_add_gtest(parse_llm_client_test SOURCES llm_client_test.cpp LIBS gh_parse gh_net nlohmann_json::nlohmann_json Threads::Threads)
target_include_directories(parse_llm_client_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/net)
target_compile_definitions(parse_rule_parser_test PRIVATE GH_PARSE_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
gh_add_gtest(parse_meaning_parser_test SOURCES meaning_parser_test.cpp LIBS gh_parse gh_text nlohmann_json::nlohmann_json)
target_compile_definitions(parse_meaning_parser_test PRIVATE GH_PARSE_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
# No free-form prompt (sets A, B, C) shares a sentence with the action inventory or with another set.
add_test(NAME parse_freeform_overlap
  COMMAND ${GH_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_freeform_overlap.py ${PROJECT_SOURCE_DIR})
gh_add_gtest(parse_part_motion_test SOURCES part_motion_test.cpp LIBS gh_parse gh_text gh_io nlohmann_json::nlohmann_json)
target_compile_definitions(parse_part_motion_test PRIVATE GH_PARSE_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
