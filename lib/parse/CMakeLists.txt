add_library(gh_parse STATIC
  parts.cpp
  lexicon.cpp
  rule_parser.cpp
  llm_parser.cpp
  meaning_parser.cpp
  part_motion.cpp
  partparse.cpp
)
target_include_directories(gh_parse PUBLIC ${PROJECT_SOURCE_DIR}/lib)
target_link_libraries(gh_parse PUBLIC gh_io PRIVATE gh_net gh_log gh_text gh_motion_inventory nlohmann_json::nlohmann_json)
