# The gsview viewer (docs/tools/gsview.md): OpenGL through function pointers only (view/gl_api.h) — GLFW
# loads libGL itself and libOSMesa is dlopen'ed for --headless, so neither is linked here; OSMesa's headers
# (PkgConfig::OSMESA's include path) give the context API's types.
find_package(X11 REQUIRED)  # the screenshot reads the window back from the X server
add_library(gh_view STATIC
  gl_api.cpp
  osmesa_context.cpp
  scene.cpp
  frame_renderer.cpp
  gsview.cpp
  x11_capture.cpp
)
target_include_directories(gh_view PUBLIC ${PROJECT_SOURCE_DIR}/lib PRIVATE ${OSMESA_INCLUDE_DIRS})
target_link_libraries(gh_view PUBLIC gh_splat gh_anim gh_body gh_io Eigen3::Eigen
  PRIVATE gh_log glfw X11::X11 TBB::tbb ${CMAKE_DL_LIBS})
