# Sentence embeddings: WordPiece tokenizer, safetensors reader, all-MiniLM-L6-v2 encoder (docs/text.md).
add_library(gh_text STATIC
  unicode.cpp
  tokenizer.cpp
  safetensors.cpp
  minilm.cpp
)
target_include_directories(gh_text PUBLIC ${PROJECT_SOURCE_DIR}/lib)
target_compile_definitions(gh_text PRIVATE GH_DEFAULT_DATA_DIR="${GH_DATA_DIR}")
target_link_libraries(gh_text PUBLIC gh_io Eigen3::Eigen PRIVATE gh_simd nlohmann_json::nlohmann_json TBB::tbb)
# The encoder's kernels are built once per ISA level and chosen at run time (minilm_kernels.h says why there
# is no per-library -march; cmake/GhIsa.cmake). -Wno-psabi silences GCC's note about wide vector arguments.
gh_isa_sources(gh_text BASELINE minilm_kernels_baseline.cpp AVX2 minilm_kernels_avx2.cpp
  AVX512 minilm_kernels_avx512.cpp OPTIONS -Wno-psabi)
