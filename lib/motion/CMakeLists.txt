add_library(gh_motion STATIC
  inventory.cpp
  pose.cpp
  synthetic.cpp
  text.cpp
  keyframes.cpp
  readers.cpp
  corpus.cpp
)
target_include_directories(gh_motion PUBLIC ${PROJECT_SOURCE_DIR}/lib)
target_link_libraries(gh_motion PUBLIC gh_io gh_body Eigen3::Eigen
  PRIVATE gh_log gh_parse TBB::tbb nlohmann_json::nlohmann_json)
