// Draws one gsview frame with OpenGL: the Gaussians rendered by OUR CPU rasteriser (splat::Render, exactly
// what gsrender computes) uploaded as an RGB8 texture onto a viewport-filling quad, then optionally the body
// mesh as a hidden-line wireframe drawn with the same OpenCV camera. GL 1.1 only (view/gl_api.h).
#pragma once

#include <cstdint>
#include <vector>

#include "splat/camera.h"
#include "splat/rasterize.h"
#include "view/gl_api.h"

namespace gh::view {

struct MeshOverlay {
    const std::vector<float>* vertices = nullptr;  // V×3, world
    const std::vector<uint32_t>* faces = nullptr;  // F×3
};

struct FrameTiming {
    double splat_ms = 0;   // CPU rasteriser
    double upload_ms = 0;  // float → RGB8 and glTexSubImage2D
    double draw_ms = 0;    // quad (and mesh) draw calls, not waiting for the GPU
};

class FrameRenderer {
  public:
    explicit FrameRenderer(const GlApi& gl) : gl_(gl) {}
    ~FrameRenderer();  // frees the texture: the context must still be current
    FrameRenderer(const FrameRenderer&) = delete;
    FrameRenderer& operator=(const FrameRenderer&) = delete;

    // Renders `gaussians` from `camera` (whose width × height must be the viewport's) and draws the frame.
    FrameTiming Draw(const splat::GaussianView& gaussians, const splat::Camera& camera,
                     const splat::RenderOptions& options, const MeshOverlay* mesh);

    // glReadPixels of `buffer` (GL_FRONT / GL_BACK; 0: the context's default) as RGB8, top row first.
    std::vector<uint8_t> ReadRgb(int width, int height, GLenum buffer) const;

    const splat::RenderOutput& last_render() const { return out_; }

  private:
    void DrawMesh(const splat::Camera& camera, const MeshOverlay& mesh);

    const GlApi& gl_;
    GLuint texture_ = 0;
    int tex_width_ = 0, tex_height_ = 0;
    splat::RenderOutput out_;                             // reused every frame
    std::vector<uint8_t> bgra8_;                          // texture upload buffer
    std::vector<uint32_t> edges_;                         // the mesh's unique edges, pairs of vertex indices
    const std::vector<uint32_t>* edges_faces_ = nullptr;  // the faces edges_ came from
};

// OpenGL matrices (column-major) equivalent to an OpenCV camera: the model-view flips y and z of
// world_to_camera, the projection maps pixel u ∈ [0, W] to NDC x ∈ [−1, 1] and pixel v ∈ [0, H] (top row
// first) to NDC y ∈ [1, −1], so a mesh vertex lands on the pixel the rasteriser puts it on.
void GlMatricesOf(const splat::Camera& camera, double near, double far, double modelview[16],
                  double projection[16]);

}  // namespace gh::view
