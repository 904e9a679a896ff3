# Splat kernels, cameras and gsrender tests.
gh_add_gtest(splat_camera_test SOURCES camera_test.cpp LIBS gh_splat)
gh_add_gtest(splat_sh_test SOURCES sh_test.cpp LIBS gh_splat)
gh_add_gtest(splat_rasterize_test SOURCES rasterize_test.cpp LIBS gh_splat TBB::tbb)
gh_add_gtest(splat_gradient_test SOURCES gradient_test.cpp LIBS gh_splat)
# The same forward/backward checks on every kernel variant: the default run takes the widest the CPU has
# (AVX-512 tiles where present), then AVX2 and the baseline SSE2.
add_test(NAME splat_rasterize_test_sse2 COMMAND splat_rasterize_test)
add_test(NAME splat_gradient_test_sse2 COMMAND splat_gradient_test)
set_tests_properties(splat_rasterize_test_sse2 splat_gradient_test_sse2 PROPERTIES ENVIRONMENT "GH_SPLAT_NO_AVX2=1")
add_test(NAME splat_rasterize_test_avx2 COMMAND splat_rasterize_test)
add_test(NAME splat_gradient_test_avx2 COMMAND splat_gradient_test)
set_tests_properties(splat_rasterize_test_avx2 splat_gradient_test_avx2 PROPERTIES ENVIRONMENT "GH_SPLAT_NO_AVX512=1")
