add_library(gh_optim STATIC
  adam.cpp
  schedule.cpp
)
target_include_directories(gh_optim PUBLIC ${PROJECT_SOURCE_DIR}/lib)
target_link_libraries(gh_optim PUBLIC gh_io PRIVATE TBB::tbb)
