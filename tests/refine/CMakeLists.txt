gh_add_gtest(refine_cameras_test SOURCES cameras_test.cpp LIBS gh_refine)
include(focal_depth_tests.cmake)  # refine_focal_depth_test
