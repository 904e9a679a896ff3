// CPU Gaussian-splat rasteriser, forward and backward (3DGS, Kerbl et al. 2023; constants as INRIA / gsplat,
// DESIGN.md §4). Multithreaded over 16×16 tiles, per-tile work clipped to each Gaussian's box, deterministic
// for a fixed thread count.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

#include "io/gaussian_ply.h"
#include "splat/camera.h"

namespace gh::splat {

// Non-owning view of Gaussian parameters in their stored parameterisation (the layout of io::GaussianCloud):
// means N×3, log_scales N×3, quats N×4 (w,x,y,z, need not be normalised), opacity logits N, SH N×K×3
// (coefficient-major, RGB interleaved), K = (sh_degree + 1)².
struct GaussianView {
    int64_t count = 0;
    int sh_degree = 0;
    const float* means = nullptr;
    const float* log_scales = nullptr;
    const float* quats = nullptr;
    const float* opacities = nullptr;
    const float* sh = nullptr;
};
GaussianView ViewOf(const io::GaussianCloud& cloud);

struct RenderOptions {
    Eigen::Vector3f background = Eigen::Vector3f::Zero();
    float near_plane = 0.2f;    // cull view-space z ≤ near (INRIA)
    bool antialiased = false;   // Mip-Splatting opacity compensation
    int sh_degree = -1;         // evaluate at most this degree (−1: the view's own)
    bool depth_outputs = true;  // write RenderOutput::depth and depth_expected (false: left empty; the
                                // backward still takes depth gradients)
};

// Everything the backward pass needs from the forward pass (projected 2D quantities, tile lists, final
// transmittance and last contributor per pixel) and the backward's scratch. Opaque; reuse one across
// iterations to avoid reallocations; one Render or RenderBackward at a time per state.
class RenderState {
  public:
    RenderState();
    ~RenderState();
    RenderState(RenderState&&) noexcept;
    RenderState& operator=(RenderState&&) noexcept;
    struct Impl;
    Impl& impl() { return *impl_; }
    const Impl& impl() const { return *impl_; }

  private:
    std::unique_ptr<Impl> impl_;
};

// The renderer's working memory for a render without a RenderState (projected splats, depth sort, tile
// lists), kept by the RenderOutput it rendered into so that the next frame reuses it. Copies start empty (two
// outputs never share it).
class RenderScratch {
  public:
    RenderScratch() = default;
    RenderScratch(const RenderScratch&) {}
    RenderScratch& operator=(const RenderScratch&) { return *this; }
    RenderScratch(RenderScratch&&) noexcept = default;
    RenderScratch& operator=(RenderScratch&&) noexcept = default;
    RenderState& state() {
        if (!state_) state_ = std::make_unique<RenderState>();
        return *state_;
    }

  private:
    std::unique_ptr<RenderState> state_;
};

// Per-pixel images, row-major, top row first.
struct RenderOutput {
    int width = 0, height = 0;
    std::vector<float> rgb;             // H×W×3, linear, not clamped
    std::vector<float> alpha;           // H×W, 1 − T_final
    std::vector<float> depth;           // H×W, "D" = Σ w z
    std::vector<float> depth_expected;  // H×W, "ED" = Σ w z / Σ w (0 where Σ w = 0)
    // Counts for diagnostics.
    int64_t num_visible = 0;          // Gaussians that touched at least one tile
    int64_t num_skipped_invalid = 0;  // non-finite or degenerate parameters, skipped
    RenderScratch scratch;            // reused by the next Render into this output without a RenderState
};

// Renders one view. When `state` is given, it is filled for RenderBackward.
RenderOutput Render(const GaussianView& gaussians, const Camera& camera, const RenderOptions& options,
                    RenderState* state = nullptr);

// The same into caller-owned buffers: `out`'s vectors are resized only when the image size changes and are
// never zero-filled (every pixel is written), so rendering every frame into one RenderOutput allocates
// nothing.
void Render(const GaussianView& gaussians, const Camera& camera, const RenderOptions& options,
            RenderState* state, RenderOutput* out);

// dL/d(output image): any may be empty (= zero). Sizes as in RenderOutput.
struct RenderGradients {
    std::vector<float> rgb;             // H×W×3
    std::vector<float> alpha;           // H×W
    std::vector<float> depth;           // H×W (D)
    std::vector<float> depth_expected;  // H×W (ED)
};

// dL/d(parameter) in the stored parameterisation, same layouts as GaussianView. Accumulated (+=) into the
// arrays, which are resized (zero-filled) to the view's size if empty.
struct GaussianGradients {
    std::vector<float> means, log_scales, quats, opacities, sh;
    void Resize(int64_t count, int sh_degree);
};

// Back-propagates through the forward pass recorded in `state` (which must come from Render with the same
// gaussians, camera and options).
void RenderBackward(const GaussianView& gaussians, const Camera& camera, const RenderOptions& options,
                    const RenderState& state, const RenderGradients& grad_output, GaussianGradients* grads);

// ---- Several views of one Gaussian set (sdsrefine's views per iteration, evalfid's CLIP-S orbit) ----

// Buffers for a batch of views, reused across iterations (nothing is allocated once sizes settle).
struct ViewBatch {
    std::vector<RenderState> states;            // one per view, for RenderViewsBackward
    std::vector<RenderOutput> outputs;          // one per view
    std::vector<GaussianGradients> view_grads;  // scratch: each view's gradients before the ordered sum
};

// Renders every camera (views in parallel, each as Render would: the same images bit for bit).
void RenderViews(const GaussianView& gaussians, const std::vector<Camera>& cameras,
                 const RenderOptions& options, ViewBatch* batch);

// Back-propagates grad_outputs[v] through view v of the last RenderViews and accumulates (+=) the sum over
// views into `grads` (resized, zero-filled, if empty). Views run in parallel into their own buffers and are
// summed in view order, so the result does not depend on the thread count.
void RenderViewsBackward(const GaussianView& gaussians, const std::vector<Camera>& cameras,
                         const RenderOptions& options, const std::vector<RenderGradients>& grad_outputs,
                         ViewBatch* batch, GaussianGradients* grads);

}  // namespace gh::splat
