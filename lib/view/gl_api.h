// The OpenGL entry points the viewer uses (GL 1.1 fixed function and vertex arrays: enough for a textured
// quad and a mesh overlay, and what Mesa's llvmpipe and OSMesa offer in any profile), called through function
// pointers. The viewer links neither libGL nor libOSMesa: libOSMesa exports its own gl* symbols, so linking
// both would let a windowed draw call land in OSMesa. Each path fetches its own table instead — the window
// through glfwGetProcAddress, headless through OSMesaGetProcAddress of a dlopen'ed libOSMesa.
#pragma once

#include <GL/gl.h>

#include <functional>
#include <string>

namespace gh::view {

// X(name) for every function, name without the gl prefix.
// clang-format off
#define GH_VIEW_GL_FUNCTIONS(X) \
    X(GetError) X(GetString) X(Viewport) X(ClearColor) X(ClearDepth) X(Clear) X(Enable) X(Disable) \
    X(Finish) X(GenTextures) X(DeleteTextures) X(BindTexture) X(TexParameteri) X(TexImage2D) \
    X(TexSubImage2D) X(PixelStorei) X(TexEnvi) X(Begin) X(End) X(TexCoord2f) X(Vertex2f) X(Color4f) \
    X(MatrixMode) X(LoadIdentity) X(LoadMatrixd) X(ReadBuffer) X(ReadPixels) X(DepthFunc) X(DepthMask) \
    X(ColorMask) X(PolygonMode) X(PolygonOffset) X(LineWidth) X(BlendFunc) X(EnableClientState) \
    X(DisableClientState) X(VertexPointer) X(DrawElements)
// clang-format on

struct GlApi {
#define GH_VIEW_GL_MEMBER(name) decltype(&::gl##name) name = nullptr;
    GH_VIEW_GL_FUNCTIONS(GH_VIEW_GL_MEMBER)
#undef GH_VIEW_GL_MEMBER

    // Fetches every entry point with `get` ("glViewport" → address); throws gh::Error naming `provider` and
    // the first function it lacks.
    void Load(const std::function<void*(const char*)>& get, const std::string& provider);

    // Throws gh::Error("GL error 0x0502 after WHAT") when glGetError reports one.
    void Check(const char* what) const;
};

}  // namespace gh::view
