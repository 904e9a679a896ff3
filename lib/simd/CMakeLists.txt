# The one run-time choice of vector instruction set for the whole library (simd/isa.h). No dependencies: it
# throws gh::Error from io/error.h, a header-only class, so it does not link gh_io.
add_library(gh_simd STATIC isa.cpp)
target_include_directories(gh_simd PUBLIC ${PROJECT_SOURCE_DIR}/lib)
