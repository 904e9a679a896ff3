# The focal depth loss (lib/refine/focal_depth.cmake's gh_refine_depth); included by tests/refine/CMakeLists.txt.
gh_add_gtest(refine_focal_depth_test SOURCES focal_depth_test.cpp LIBS gh_refine_depth gh_body gh_splat gh_io)
