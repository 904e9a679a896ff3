gh_add_gtest(refine_cameras_test SOURCES cameras_test.cpp LIBS gh_refine)
