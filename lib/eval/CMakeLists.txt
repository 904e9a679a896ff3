add_library(gh_eval STATIC
  fid.cpp
  fid_kernels_generic.cpp
  fid_kernels_avx2.cpp
  fid_kernels_avx512.cpp
  features.cpp
  t2m.cpp
  clip.cpp
  leakage.cpp
  report.cpp
  evalfid.cpp
)
# The FID kernels are built once per ISA and picked at run time (see fid_kernels.h); only these two files get
# the vector flags, so no other object's Eigen layout changes.
set_source_files_properties(fid_kernels_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma;-Wno-psabi")
set_source_files_properties(fid_kernels_avx512.cpp PROPERTIES
  COMPILE_OPTIONS "-mavx512f;-mavx512dq;-mavx512vl;-mavx2;-mfma;-Wno-psabi;-Wno-maybe-uninitialized;-Wno-uninitialized")
target_include_directories(gh_eval PUBLIC ${PROJECT_SOURCE_DIR}/lib)
target_link_libraries(gh_eval PUBLIC gh_body gh_io Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE gh_log TBB::tbb ZLIB::ZLIB opencv_core opencv_imgproc)
