add_library(gh_body STATIC
  body_model.cpp
  body_gaussians.cpp
  mesh_io.cpp
  pose_io.cpp
  smpl2gs.cpp
)
target_include_directories(gh_body PUBLIC ${PROJECT_SOURCE_DIR}/lib)
target_compile_definitions(gh_body PRIVATE GH_DEFAULT_DATA_DIR="${GH_DATA_DIR}")
target_link_libraries(gh_body PUBLIC gh_io gh_cli Eigen3::Eigen PRIVATE CGAL::CGAL OpenMeshCore TBB::tbb)
