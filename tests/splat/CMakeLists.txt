# Splat kernels, cameras and gsrender tests.
gh_add_gtest(splat_camera_test SOURCES camera_test.cpp LIBS gh_splat)
gh_add_gtest(splat_sh_test SOURCES sh_test.cpp LIBS gh_splat)
gh_add_gtest(splat_rasterize_test SOURCES rasterize_test.cpp LIBS gh_splat TBB::tbb)
gh_add_gtest(splat_gradient_test SOURCES gradient_test.cpp LIBS gh_splat)
# The same checks on every kernel build (4×4, 4×2, 4×1 blocks; 8- and 4-wide projection lanes): the discovered
# tests run the machine's best level, these the others (`*_avx2`, `*_baseline`; tests/CMakeLists.txt).
gh_add_isa_test(splat_camera_test)
gh_add_isa_test(splat_sh_test)
gh_add_isa_test(splat_rasterize_test)
gh_add_isa_test(splat_gradient_test)
