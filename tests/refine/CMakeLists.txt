gh_add_gtest(refine_cameras_test SOURCES cameras_test.cpp LIBS gh_refine)
gh_add_gtest(refine_sds_test SOURCES sds_test.cpp LIBS gh_refine)
gh_add_gtest(refine_test SOURCES refine_test.cpp LIBS gh_refine)
include(focal_depth_tests.cmake)  # the focal depth loss tests (seed 001)
