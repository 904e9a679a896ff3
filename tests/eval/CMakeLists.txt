gh_add_gtest(eval_fid_test SOURCES fid_test.cpp LIBS gh_eval TBB::tbb)
gh_add_gtest(eval_features_test SOURCES features_test.cpp LIBS gh_eval)
gh_add_gtest(eval_t2m_test SOURCES t2m_test.cpp LIBS gh_eval)
gh_add_gtest(eval_clip_test SOURCES clip_test.cpp LIBS gh_eval)
gh_add_gtest(eval_leakage_test SOURCES leakage_test.cpp LIBS gh_eval)
# Every FID kernel build (baseline, AVX2, AVX-512) through the same checks (tests/CMakeLists.txt).
foreach(target eval_fid_test eval_features_test eval_t2m_test eval_clip_test eval_leakage_test)
  gh_add_isa_test(${target})
endforeach()
