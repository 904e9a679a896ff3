gh_add_gtest(motion_inventory_test SOURCES inventory_test.cpp LIBS gh_motion gh_body)
gh_add_gtest(motion_synthetic_test SOURCES synthetic_test.cpp LIBS gh_motion gh_body TBB::tbb)
gh_add_gtest(motion_intersection_test SOURCES intersection_test.cpp LIBS gh_motion gh_body embree)
gh_add_gtest(motion_readers_test SOURCES readers_test.cpp LIBS gh_motion gh_io)
