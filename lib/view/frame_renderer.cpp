#include "view/frame_renderer.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <set>
#include <utility>

namespace gh::view {
namespace {

using Clock = std::chrono::steady_clock;

double Ms(Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double, std::milli>(b - a).count();
}

// io::EncodeByte(v, kLinear) — round(255 · clamp(v, 0, 1)), NaN → 0 — so the texture holds the bytes
// gsrender writes to its PNG.
inline uint8_t Byte(float v) {
    if (!(v > 0)) return 0;
    if (v >= 1) return 255;
    return static_cast<uint8_t>(static_cast<double>(v) * 255.0 + 0.5);
}

}  // namespace

void GlMatricesOf(const splat::Camera& c, double near, double far, double mv[16], double pr[16]) {
    // Model-view: GL eye = diag(1, −1, −1) · OpenCV camera.
    const Eigen::Matrix4d flip = Eigen::Vector4d(1, -1, -1, 1).asDiagonal();
    const Eigen::Matrix4d m = flip * c.world_to_camera;
    Eigen::Matrix4d p = Eigen::Matrix4d::Zero();
    const double w = c.width, h = c.height;
    p(0, 0) = 2 * c.fx / w;
    p(0, 2) = 1 - 2 * c.cx / w;
    p(1, 1) = 2 * c.fy / h;
    p(1, 2) = 2 * c.cy / h - 1;
    p(2, 2) = -(far + near) / (far - near);
    p(2, 3) = -2 * far * near / (far - near);
    p(3, 2) = -1;
    Eigen::Map<Eigen::Matrix4d>{mv} = m;  // Eigen is column-major, as GL
    Eigen::Map<Eigen::Matrix4d>{pr} = p;
}

FrameRenderer::~FrameRenderer() {
    if (texture_ != 0) gl_.DeleteTextures(1, &texture_);
}

FrameTiming FrameRenderer::Draw(const splat::GaussianView& gaussians, const splat::Camera& camera,
                                const splat::RenderOptions& options, const MeshOverlay* mesh) {
    FrameTiming t;
    const auto t0 = Clock::now();
    splat::Render(gaussians, camera, options, nullptr, &out_);
    const auto t1 = Clock::now();

    const int w = camera.width, h = camera.height;
    // BGRA bytes: the layout Mesa's textures keep, so glTexSubImage2D is a copy rather than a conversion.
    bgra8_.resize(static_cast<size_t>(w) * h * 4);
    tbb::parallel_for(tbb::blocked_range<int>(0, h, 16), [&](const tbb::blocked_range<int>& rows) {
        for (int y = rows.begin(); y < rows.end(); ++y) {
            const float* src = out_.rgb.data() + static_cast<size_t>(y) * w * 3;
            uint8_t* dst = bgra8_.data() + static_cast<size_t>(y) * w * 4;
            for (int x = 0; x < w; ++x, src += 3, dst += 4) {
                dst[0] = Byte(src[2]);
                dst[1] = Byte(src[1]);
                dst[2] = Byte(src[0]);
                dst[3] = 255;
            }
        }
    });
    gl_.PixelStorei(GL_UNPACK_ALIGNMENT, 4);
    if (texture_ == 0) gl_.GenTextures(1, &texture_);
    gl_.BindTexture(GL_TEXTURE_2D, texture_);
    if (w != tex_width_ || h != tex_height_) {
        // Nearest sampling of a texture the viewport's size: each pixel shows exactly its own texel.
        gl_.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
        gl_.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
        gl_.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
        gl_.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
        gl_.TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, w, h, 0, GL_BGRA, GL_UNSIGNED_INT_8_8_8_8_REV,
                       bgra8_.data());
        tex_width_ = w;
        tex_height_ = h;
    } else {
        gl_.TexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, w, h, GL_BGRA, GL_UNSIGNED_INT_8_8_8_8_REV, bgra8_.data());
    }
    const auto t2 = Clock::now();

    gl_.Viewport(0, 0, w, h);
    gl_.Disable(GL_DEPTH_TEST);
    gl_.Disable(GL_BLEND);
    gl_.MatrixMode(GL_PROJECTION);
    gl_.LoadIdentity();
    gl_.MatrixMode(GL_MODELVIEW);
    gl_.LoadIdentity();
    gl_.Enable(GL_TEXTURE_2D);
    gl_.TexEnvi(GL_TEXTURE_ENV, GL_TEXTURE_ENV_MODE, GL_REPLACE);
    // Texture row 0 is the image's top row: map it to the top of the viewport.
    gl_.Begin(GL_QUADS);
    gl_.TexCoord2f(0, 1);
    gl_.Vertex2f(-1, -1);
    gl_.TexCoord2f(1, 1);
    gl_.Vertex2f(1, -1);
    gl_.TexCoord2f(1, 0);
    gl_.Vertex2f(1, 1);
    gl_.TexCoord2f(0, 0);
    gl_.Vertex2f(-1, 1);
    gl_.End();
    gl_.Disable(GL_TEXTURE_2D);
    if (mesh != nullptr && mesh->vertices != nullptr && !mesh->faces->empty()) DrawMesh(camera, *mesh);
    gl_.Check("drawing the frame");
    const auto t3 = Clock::now();
    t.splat_ms = Ms(t0, t1);
    t.upload_ms = Ms(t1, t2);
    t.draw_ms = Ms(t2, t3);
    return t;
}

void FrameRenderer::DrawMesh(const splat::Camera& camera, const MeshOverlay& mesh) {
    double mv[16], pr[16];
    GlMatricesOf(camera, 0.05, 100.0, mv, pr);
    gl_.MatrixMode(GL_PROJECTION);
    gl_.LoadMatrixd(pr);
    gl_.MatrixMode(GL_MODELVIEW);
    gl_.LoadMatrixd(mv);
    gl_.ClearDepth(1.0);
    gl_.Clear(GL_DEPTH_BUFFER_BIT);
    gl_.Enable(GL_DEPTH_TEST);
    gl_.DepthFunc(GL_LEQUAL);
    gl_.EnableClientState(GL_VERTEX_ARRAY);
    gl_.VertexPointer(3, GL_FLOAT, 0, mesh.vertices->data());
    const GLsizei count = static_cast<GLsizei>(mesh.faces->size());
    if (edges_faces_ != mesh.faces || edges_.empty()) {  // each edge once (PolygonMode LINE draws it twice)
        std::vector<std::pair<uint32_t, uint32_t>> e;
        e.reserve(mesh.faces->size());
        for (size_t f = 0; f + 2 < mesh.faces->size(); f += 3) {
            for (int k = 0; k < 3; ++k) {
                const uint32_t a = (*mesh.faces)[f + k], b = (*mesh.faces)[f + (k + 1) % 3];
                e.emplace_back(std::min(a, b), std::max(a, b));
            }
        }
        std::sort(e.begin(), e.end());
        e.erase(std::unique(e.begin(), e.end()), e.end());
        edges_.clear();
        for (const auto& [a, b] : e) edges_.insert(edges_.end(), {a, b});
        edges_faces_ = mesh.faces;
    }
    // Hidden-line wireframe: the filled mesh into the depth buffer only (pushed back a little), then its
    // edges where they are in front.
    gl_.ColorMask(GL_FALSE, GL_FALSE, GL_FALSE, GL_FALSE);
    gl_.Enable(GL_POLYGON_OFFSET_FILL);
    gl_.PolygonOffset(1.0f, 1.0f);
    gl_.DrawElements(GL_TRIANGLES, count, GL_UNSIGNED_INT, mesh.faces->data());
    gl_.Disable(GL_POLYGON_OFFSET_FILL);
    gl_.ColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
    gl_.DepthMask(GL_FALSE);
    gl_.Enable(GL_BLEND);
    gl_.BlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
    gl_.Color4f(1.0f, 1.0f, 1.0f, 0.3f);
    gl_.DrawElements(GL_LINES, static_cast<GLsizei>(edges_.size()), GL_UNSIGNED_INT, edges_.data());
    gl_.Color4f(1.0f, 1.0f, 1.0f, 1.0f);
    gl_.Disable(GL_BLEND);
    gl_.DepthMask(GL_TRUE);
    gl_.Disable(GL_DEPTH_TEST);
    gl_.DisableClientState(GL_VERTEX_ARRAY);
}

std::vector<uint8_t> FrameRenderer::ReadRgb(int width, int height, GLenum buffer) const {
    gl_.Finish();
    if (buffer != 0) gl_.ReadBuffer(buffer);
    gl_.PixelStorei(GL_PACK_ALIGNMENT, 1);
    std::vector<uint8_t> gl_rows(static_cast<size_t>(width) * height * 3);
    gl_.ReadPixels(0, 0, width, height, GL_RGB, GL_UNSIGNED_BYTE, gl_rows.data());
    gl_.Check("glReadPixels");
    std::vector<uint8_t> rgb(gl_rows.size());
    const size_t row = static_cast<size_t>(width) * 3;
    for (int y = 0; y < height; ++y) {
        std::copy_n(gl_rows.data() + (height - 1 - y) * row, row, rgb.data() + y * row);
    }
    return rgb;
}

}  // namespace gh::view
