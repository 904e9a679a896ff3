# Sentence embeddings: WordPiece tokenizer, safetensors reader, all-MiniLM-L6-v2 encoder (docs/text.md).
add_library(gh_text STATIC
  unicode.cpp
  tokenizer.cpp
  safetensors.cpp
  minilm.cpp
)
target_include_directories(gh_text PUBLIC ${PROJECT_SOURCE_DIR}/lib)
target_compile_definitions(gh_text PRIVATE GH_DEFAULT_DATA_DIR="${GH_DATA_DIR}")
target_link_libraries(gh_text PUBLIC gh_io Eigen3::Eigen PRIVATE nlohmann_json::nlohmann_json TBB::tbb)
