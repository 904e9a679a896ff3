add_library(gh_body STATIC
  body_model.cpp
  body_gaussians.cpp
  mesh_io.cpp
  mesh_gaussians.cpp
  mesh2gs.cpp
  pose_io.cpp
  smpl2gs.cpp
)
target_include_directories(gh_body PUBLIC ${PROJECT_SOURCE_DIR}/lib)
target_link_libraries(gh_body PUBLIC gh_io Eigen3::Eigen PRIVATE gh_log CGAL::CGAL OpenMeshCore TBB::tbb)
# OpenMesh's property containers (instantiated by the mesh reader) trip GCC 12's -Wmaybe-uninitialized inside
# std::allocator; the warning is in OpenMesh's headers, not ours.
set_source_files_properties(mesh_io.cpp PROPERTIES COMPILE_OPTIONS "-Wno-maybe-uninitialized")
