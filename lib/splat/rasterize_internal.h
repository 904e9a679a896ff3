// Internals of the rasteriser shared by rasterize.cpp and the tests: the kernel is templated on the scalar type
// (float in production, double for finite-difference gradient checks); both are instantiated in rasterize.cpp.
#pragma once

#include <cstdint>
#include <vector>

#include "splat/camera.h"
#include "splat/rasterize.h"

namespace gh::splat::internal {

constexpr int kTileSize = 16;
constexpr int kLanes = 8;  // pixels per SIMD row chunk; a tile row is two chunks

// GaussianView with a scalar type of choice.
template <typename S>
struct GaussiansT {
    int64_t count = 0;
    int sh_degree = 0;
    const S* means = nullptr;
    const S* log_scales = nullptr;
    const S* quats = nullptr;
    const S* opacities = nullptr;
    const S* sh = nullptr;
};

template <typename S>
struct ImagesT {
    int width = 0, height = 0;
    std::vector<S> rgb, alpha, depth, depth_expected;
    int64_t num_visible = 0;
    int64_t num_skipped_invalid = 0;
};

// dL/d(output image); null = zero. Sizes as in ImagesT.
template <typename S>
struct GradImagesT {
    const S* rgb = nullptr;
    const S* alpha = nullptr;
    const S* depth = nullptr;
    const S* depth_expected = nullptr;
};

template <typename S>
struct GradsT {
    std::vector<S> means, log_scales, quats, opacities, sh;
};

// What the tile loops read per Gaussian (projected mean, conic, effective opacity, colour, depth, pixel box).
template <typename S>
struct alignas(16 * sizeof(S)) Splat {  // one cache line for float
    S u, v;          // mean in pixel coordinates (pixel (i, j) centre at (i + 0.5, j + 0.5))
    S a, b, c;       // conic = inverse of the dilated 2D covariance
    S opacity;       // sigmoid(logit) · ρ (ρ = 1 unless antialiased)
    S color[3];      // max(SH + 0.5, 0)
    S depth;         // view-space z of the mean
    S r2;            // α ≥ 1/255 only where dᵀ (a b; b c) d ≤ r2 (with a rounding margin; +Inf: no bound)
    int32_t box[4];  // inclusive pixel box x0, y0, x1, y1, clipped to the image
};

enum : uint8_t { kCulled = 0, kVisible = 1, kInvalid = 2 };

template <typename S>
struct StateT {
    int width = 0, height = 0, tiles_x = 0, tiles_y = 0;
    int sh_degree = 0;  // degree evaluated
    int64_t count = 0;
    std::vector<uint8_t> status;            // N
    std::vector<Splat<S>> splats;           // N (valid where status == kVisible)
    std::vector<int32_t> order;             // visible Gaussians, front to back (depth, then index)
    std::vector<int64_t> pair_offsets;      // order.size() + 1: each visible Gaussian's (tile) pairs
    std::vector<int64_t> pair_entries;      // pair → its position in tile_entries (tiles row-major)
    std::vector<int64_t> tile_offsets;      // tiles + 1
    std::vector<Splat<S>> sorted;           // splats in depth order (rank r = order[r]): tile loops read these
    std::vector<int32_t> tile_entries;      // ranks into `sorted`, per tile front to back
    std::vector<S> final_t;                 // H×W
    std::vector<S> weight_sum;              // H×W, Σ α T
    std::vector<S> depth_expected;          // H×W
    std::vector<int32_t> last;              // H×W: contributors end (index into the tile's list + 1)
};

template <typename S>
void RenderT(const GaussiansT<S>& gaussians, const Camera& camera, const RenderOptions& options,
             ImagesT<S>* out, StateT<S>* state);

// grad_output images may be empty (zero); grads are resized and zero-filled if empty, then accumulated.
template <typename S>
void RenderBackwardT(const GaussiansT<S>& gaussians, const Camera& camera, const RenderOptions& options,
                     const StateT<S>& state, const GradImagesT<S>& grad_output, GradsT<S>* grads);

}  // namespace gh::splat::internal

namespace gh::splat {

// The opaque state behind RenderState (visible here so benchmarks and tests can inspect tile lists).
struct RenderState::Impl {
    internal::StateT<float> state;
};

}  // namespace gh::splat
