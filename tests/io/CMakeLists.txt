gh_add_gtest(io_file_test SOURCES file_test.cpp LIBS gh_io)
gh_add_gtest(io_npz_test SOURCES npz_test.cpp LIBS gh_io)
gh_add_gtest(io_ply_test SOURCES ply_test.cpp LIBS gh_io)
gh_add_gtest(io_gaussian_ply_test SOURCES gaussian_ply_test.cpp LIBS gh_io)
