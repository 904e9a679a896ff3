add_library(gh_splat STATIC
  camera.cpp
  rasterize.cpp
  project.cpp
  binning.cpp
  tiles.cpp
  sh.cpp
)
# gsrender writes PNG/EXR/MP4 through io/image.h (OpenCV, OpenEXR): not in the core build (GH_CORE_ONLY).
if(NOT GH_CORE_ONLY)
  target_sources(gh_splat PRIVATE gsrender.cpp)
endif()
target_include_directories(gh_splat PUBLIC ${PROJECT_SOURCE_DIR}/lib)
target_link_libraries(gh_splat PUBLIC gh_io Eigen3::Eigen PRIVATE TBB::tbb nlohmann_json::nlohmann_json gh_log
  gh_simd)
# The float tile and projection kernels (kernels.inc, vector extensions), one translation unit per ISA level,
# chosen at run time by simd::ActiveIsa() (cmake/GhIsa.cmake; the AVX-512 build has the tile kernels only).
gh_isa_sources(gh_splat BASELINE kernels_baseline.cpp AVX2 kernels_avx2.cpp AVX512 kernels_avx512.cpp
  OPTIONS -Wno-psabi)
