add_library(gh_io STATIC
  error.cpp
  file.cpp
  data_path.cpp
  npz.cpp
  ply.cpp
  gaussian_ply.cpp
  utf8.cpp
  image.cpp
)
target_include_directories(gh_io PUBLIC ${PROJECT_SOURCE_DIR}/lib)
target_compile_definitions(gh_io PRIVATE GH_DEFAULT_DATA_DIR="${GH_DATA_DIR}")
target_link_libraries(gh_io PUBLIC Eigen3::Eigen PRIVATE ZLIB::ZLIB
  opencv_core opencv_imgcodecs opencv_videoio OpenEXR::OpenEXR)
