add_executable(partparse main.cpp)
target_link_libraries(partparse PRIVATE gh_parse gh_cli)

# The part-motion head's training input (scripts/train_part_motion.py); a developer tool, not installed.
add_executable(partparse-features features.cpp)
target_link_libraries(partparse-features PRIVATE gh_parse gh_text gh_io nlohmann_json::nlohmann_json)
