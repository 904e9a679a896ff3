gh_add_gtest(body_model_test SOURCES body_model_test.cpp LIBS gh_body)
gh_add_gtest(body_gaussians_test SOURCES body_gaussians_test.cpp LIBS gh_body)
gh_add_gtest(body_default_model_test SOURCES default_model_test.cpp LIBS gh_body CGAL::CGAL)
gh_add_gtest(body_mesh_io_test SOURCES mesh_io_test.cpp LIBS gh_body gh_io)
