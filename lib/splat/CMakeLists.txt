add_library(gh_splat STATIC
  camera.cpp
  rasterize.cpp
  project.cpp
  binning.cpp
  tiles.cpp
  sh.cpp
  gsrender.cpp
)
target_include_directories(gh_splat PUBLIC ${PROJECT_SOURCE_DIR}/lib)
target_link_libraries(gh_splat PUBLIC gh_io Eigen3::Eigen PRIVATE TBB::tbb nlohmann_json::nlohmann_json gh_log)
# The tile kernels use vector extensions: an SSE2 build plus an AVX2/FMA clone chosen at run time (see
# rasterize.cpp: a global -march would change Eigen's struct layouts between libraries). -Wno-psabi silences
# GCC's note about 32-byte vector arguments in the clone.
target_compile_options(gh_splat PRIVATE -Wno-psabi)
