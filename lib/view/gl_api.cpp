#include "view/gl_api.h"

#include <cstdio>

#include "io/error.h"

namespace gh::view {

void GlApi::Load(const std::function<void*(const char*)>& get, const std::string& provider) {
#define GH_VIEW_GL_LOAD(name)                                 \
    name = reinterpret_cast<decltype(name)>(get("gl" #name)); \
    if (name == nullptr) throw Error(provider + " has no OpenGL function gl" #name);
    GH_VIEW_GL_FUNCTIONS(GH_VIEW_GL_LOAD)
#undef GH_VIEW_GL_LOAD
}

void GlApi::Check(const char* what) const {
    const GLenum e = GetError();
    if (e == GL_NO_ERROR) return;
    char buf[96];
    std::snprintf(buf, sizeof(buf), "OpenGL error 0x%04x after %s", static_cast<unsigned>(e), what);
    throw Error(buf);
}

}  // namespace gh::view
