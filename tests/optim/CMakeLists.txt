gh_add_gtest(optim_test SOURCES adam_test.cpp schedule_test.cpp LIBS gh_optim)
