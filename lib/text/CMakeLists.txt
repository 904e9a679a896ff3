# Sentence embeddings: WordPiece tokenizer, safetensors reader, all-MiniLM-L6-v2 encoder (docs/text.md).
add_library(gh_text STATIC
  unicode.cpp
  tokenizer.cpp
  safetensors.cpp
  minilm.cpp
  minilm_kernels_generic.cpp
  minilm_kernels_avx2.cpp
  minilm_kernels_avx512.cpp
)
target_include_directories(gh_text PUBLIC ${PROJECT_SOURCE_DIR}/lib)
target_compile_definitions(gh_text PRIVATE GH_DEFAULT_DATA_DIR="${GH_DATA_DIR}")
target_link_libraries(gh_text PUBLIC gh_io Eigen3::Eigen PRIVATE nlohmann_json::nlohmann_json TBB::tbb)
# The encoder's kernels are built once per vector ISA and chosen at run time (minilm_kernels.h says why there
# is no per-library -march). -Wno-psabi silences GCC's note about wide vector arguments; the uninitialized
# warnings come from inside GCC's AVX-512 intrinsics headers (as in lib/eval).
set_source_files_properties(minilm_kernels_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma;-Wno-psabi")
set_source_files_properties(minilm_kernels_avx512.cpp PROPERTIES
  COMPILE_OPTIONS
  "-mavx512f;-mavx512dq;-mavx512vl;-mavx2;-mfma;-Wno-psabi;-Wno-maybe-uninitialized;-Wno-uninitialized")
set_source_files_properties(minilm_kernels_generic.cpp PROPERTIES COMPILE_OPTIONS "-Wno-psabi")
