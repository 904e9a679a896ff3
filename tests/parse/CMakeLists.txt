gh_add_gtest(parse_rule_parser_test SOURCES rule_parser_test.cpp LIBS gh_parse nlohmann_json::nlohmann_json)
gh_add_gtest(parse_llm_client_test SOURCES llm_client_test.cpp LIBS gh_parse nlohmann_json::nlohmann_json Threads::Threads)
target_compile_definitions(parse_rule_parser_test PRIVATE GH_PARSE_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
