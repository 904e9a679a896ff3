# One library, one static target per module. Modules see each other as "module/header.h".
add_subdirectory(simd)
add_subdirectory(io)
add_subdirectory(cli)
if(GH_CORE_ONLY)
  # The core build (top-level CMakeLists.txt) keeps body's model and poses and leaves out its Gaussian
  # placement (CGAL), mesh I/O (OpenMesh) and smpl2gs, whose packages do not cross-install cheaply. The
  # same target, from lib/body's core sources (keep in step with lib/body/CMakeLists.txt).
  add_library(gh_body STATIC body/body_model.cpp body/pose_io.cpp)
  target_include_directories(gh_body PUBLIC ${PROJECT_SOURCE_DIR}/lib)
  target_compile_definitions(gh_body PRIVATE GH_DEFAULT_DATA_DIR="${GH_DATA_DIR}")
  target_link_libraries(gh_body PUBLIC gh_io Eigen3::Eigen PRIVATE gh_log TBB::tbb)
else()
  add_subdirectory(body)
endif()
add_subdirectory(splat)
add_subdirectory(eval)
add_subdirectory(text)
if(NOT GH_CORE_ONLY)
  add_subdirectory(net)    # HTTP(S) on libcurl and the Open Inference Protocol
  add_subdirectory(parse)  # tools only: not part of the core build
  add_subdirectory(optim)
  add_subdirectory(refine)
endif()
if(NOT GH_CORE_ONLY)
  add_subdirectory(motion)  # the corpus and the dataset readers (links lib/parse)
  add_subdirectory(anim)  # skinning and the animate tool's entry point (links lib/motion)
  add_subdirectory(view)  # the gsview viewer (GLFW window, OSMesa headless; links lib/anim)
endif()
