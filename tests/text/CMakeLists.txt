gh_add_gtest(text_unicode_test SOURCES unicode_test.cpp LIBS gh_text)
gh_add_gtest(text_tokenizer_test SOURCES tokenizer_test.cpp LIBS gh_text)
gh_add_gtest(text_safetensors_test SOURCES safetensors_test.cpp LIBS gh_text)
# Needs the MiniLM weights (`make deps`); fails, never skips, when they are absent.
gh_add_gtest(text_minilm_test SOURCES minilm_test.cpp LIBS gh_text)
# The encoder checks again on the baseline kernels and on AVX2 (the default is the best ISA the CPU has; an
# ISA it lacks falls back to the next one down).
add_test(NAME text_minilm_test_generic COMMAND text_minilm_test)
add_test(NAME text_minilm_test_avx2 COMMAND text_minilm_test)
set_tests_properties(text_minilm_test_generic PROPERTIES ENVIRONMENT "GH_MINILM_ISA=generic")
set_tests_properties(text_minilm_test_avx2 PROPERTIES ENVIRONMENT "GH_MINILM_ISA=avx2")
