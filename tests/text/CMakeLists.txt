gh_add_gtest(text_unicode_test SOURCES unicode_test.cpp LIBS gh_text)
gh_add_gtest(text_tokenizer_test SOURCES tokenizer_test.cpp LIBS gh_text)
gh_add_gtest(text_safetensors_test SOURCES safetensors_test.cpp LIBS gh_text)
# Needs the MiniLM weights (`make deps`); fails, never skips, when they are absent.
gh_add_gtest(text_minilm_test SOURCES minilm_test.cpp LIBS gh_text)
# The encoder checks again on every other kernel build (`*_avx2`, `*_baseline`; tests/CMakeLists.txt).
foreach(target text_unicode_test text_tokenizer_test text_safetensors_test text_minilm_test)
  gh_add_isa_test(${target})
endforeach()
