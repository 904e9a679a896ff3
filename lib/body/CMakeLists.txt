add_library(gh_body STATIC
  body_model.cpp
  body_gaussians.cpp
  mesh_io.cpp
  pose_io.cpp
  smpl2gs.cpp
)
target_include_directories(gh_body PUBLIC ${PROJECT_SOURCE_DIR}/lib)
target_link_libraries(gh_body PUBLIC gh_io Eigen3::Eigen PRIVATE gh_log CGAL::CGAL OpenMeshCore TBB::tbb)
