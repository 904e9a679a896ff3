// An offscreen OpenGL context from OSMesa (Mesa's software renderer), for `gsview --headless`. libOSMesa is
// dlopen'ed here, only when a headless context is made, so the windowed viewer never has OSMesa's gl*
// symbols in its process (view/gl_api.h).
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "view/gl_api.h"

namespace gh::view {

class OsmesaContext {
  public:
    // An RGBA8 colour buffer of width × height with a 24-bit depth buffer, made current. Throws gh::Error
    // when libOSMesa cannot be loaded or the context cannot be made.
    OsmesaContext(int width, int height);
    ~OsmesaContext();
    OsmesaContext(const OsmesaContext&) = delete;
    OsmesaContext& operator=(const OsmesaContext&) = delete;

    const GlApi& gl() const { return gl_; }
    int width() const { return width_; }
    int height() const { return height_; }

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
    GlApi gl_;
    int width_ = 0, height_ = 0;
};

}  // namespace gh::view
