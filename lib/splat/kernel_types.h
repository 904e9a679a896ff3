// The plain data the splat stages share (no Eigen): constants, the kernels' camera, parameter views, images,
// the per-Gaussian record and the render state. Split from rasterize_internal.h so that the per-ISA kernel
// translation units (kernels.inc), which are compiled with vector flags, never include Eigen: Eigen's
// fixed-size types change layout under AVX, and its inline functions must not be emitted with AVX code.
#pragma once

#include <cstdint>
#include <vector>

namespace gh::splat::internal {

constexpr int kTileSize = 16;
constexpr int kLanes = 8;  // pixels per row chunk of the scalar (double) tile loops

constexpr double kLowPass = 0.3;           // added to the 2D covariance diagonal
constexpr double kMinAlpha = 1.0 / 255.0;  // contributions below are skipped
constexpr double kMaxAlpha = 0.99;
constexpr double kMinTransmittance = 1e-4;  // early stop
constexpr double kFovClamp = 1.3;           // Jacobian evaluated at |x/z| ≤ 1.3·tan(fov/2)
constexpr double kMinCompensation = 0.005;  // antialiased ρ lower bound

template <typename S>
struct CameraS {
    S rot[9];  // world-to-camera rotation, row-major
    S trans[3];
    S center[3];
    S fx, fy, cx, cy;
    S lim_x, lim_y;  // clamp of x/z and y/z for the Jacobian
    int width, height;
};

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
    S u, v;      // mean in pixel coordinates (pixel (i, j) centre at (i + 0.5, j + 0.5))
    S a, b, c;   // conic = inverse of the dilated 2D covariance
    S opacity;   // sigmoid(logit) · ρ (ρ = 1 unless antialiased)
    S color[3];  // max(SH + 0.5, 0)
    S depth;     // view-space z of the mean
    S r2;        // α ≥ 1/255 only where dᵀ (a b; b c) d ≤ r2 (with a rounding margin; +Inf: no bound)
    int32_t box[4];  // inclusive pixel box x0, y0, x1, y1, clipped to the image
};

enum : uint8_t { kCulled = 0, kVisible = 1, kInvalid = 2 };

template <typename S>
struct StateT {
    int width = 0, height = 0, tiles_x = 0, tiles_y = 0;
    int sh_degree = 0;  // degree evaluated
    int64_t count = 0;
    std::vector<uint8_t> status;                     // N
    std::vector<Splat<S>> splats;                    // N (valid where status == kVisible)
    std::vector<int32_t> order;                      // visible Gaussians, front to back (depth, then index)
    std::vector<int32_t> rank;                       // N: position of a visible Gaussian in `order`
    std::vector<uint32_t> sort_keys, sort_keys_tmp;  // scratch of the depth sort (kept to avoid reallocation)
    std::vector<int32_t> sort_values_tmp;
    std::vector<int32_t> tile_rects;    // scratch: N×4, each visible Gaussian's tile rectangle
    std::vector<int32_t> ranked_rects;  // scratch: the same in depth order
    std::vector<int64_t> tile_cursor;   // scratch: per-chunk tile counters of the binning
    std::vector<int64_t>
        pair_offsets;  // order.size() + 1: each visible Gaussian's (tile) pairs, in tile order
    std::vector<int64_t> entry_pairs;  // tile entry → its pair (pairs are grouped by Gaussian, depth order)
    std::vector<int64_t> tile_offsets;  // tiles + 1
    std::vector<int32_t> tile_entries;  // Gaussian indices (into `splats`), per tile front to back
    // Per pixel, tile-major (kTileSize² entries per tile, padding pixels of edge tiles included) in the order
    // of the kernel pair that writes and reads them (row-major in the scalar loops, vector blocks in the
    // float kernels): private to the forward/backward pair, so each stores its registers as they are.
    std::vector<S> final_t;     // T_final
    std::vector<S> weight_sum;  // Σ α T
    std::vector<S> depth;       // D = Σ α T z
    std::vector<int32_t> last;  // contributors end (index into the tile's list + 1)
    // Scratch of the backward pass: per-pair partial derivatives (pair-major), their per-Gaussian sums (depth
    // order) and whether any term was non-zero. One backward at a time per state.
    mutable std::vector<S> pair_grads, rank_grads;
    mutable std::vector<uint8_t> rank_has;
};

// Per (tile, Gaussian) pair partial derivatives w.r.t. the splat's 2D quantities:
enum PairGrad { kGu, kGv, kGa, kGb, kGc, kGo, kGr, kGg, kGbl, kGz, kPairGrads };

// What the projection reads of RenderOptions (the Eigen-free part).
struct ProjectOptions {
    float near_plane;
    bool antialiased;
};

// ---- The float vector kernels, built once per ISA level (lib/simd, docs/simd.md) ----
// kernels.inc, compiled as kernels_baseline.cpp (4 lanes: SSE2 on x86-64, NEON on aarch64) and on x86-64 as
// kernels_avx2.cpp (8 lanes) and kernels_avx512.cpp (16-lane tiles; the projection stays on the 8-lane AVX2
// build: its share of a frame is small). tiles.cpp and project.cpp call the build of simd::ActiveIsa().
#define GH_SPLAT_TILE_KERNELS                                                                   \
    void ForwardTileF(int tile, const float background[3], bool write_state, StateT<float>* st, \
                      ImagesT<float>* out);                                                     \
    void BackwardTileF(int tile, const float background[3], const StateT<float>& st,            \
                       const GradImagesT<float>& grad_out, float* pair_grads);
// Projection of Gaussians [begin, end) into st (status, splats); the chain of the summed pair gradients of
// the visible ones among [begin, end) back to their parameters (+=).
#define GH_SPLAT_PROJECT_KERNELS                                                                         \
    void PreprocessRangeF(const GaussiansT<float>& g, const CameraS<float>& cam,                         \
                          const ProjectOptions& options, int degree, int64_t begin, int64_t end,         \
                          StateT<float>* st);                                                            \
    void BackwardRangeF(const GaussiansT<float>& g, const CameraS<float>& cam,                           \
                        const ProjectOptions& options, const StateT<float>& st, const float* rank_grads, \
                        const uint8_t* rank_has, int64_t begin, int64_t end, GradsT<float>* grads);
namespace baseline {
GH_SPLAT_TILE_KERNELS
GH_SPLAT_PROJECT_KERNELS
}  // namespace baseline
#if defined(__x86_64__)
namespace avx2 {
GH_SPLAT_TILE_KERNELS
GH_SPLAT_PROJECT_KERNELS
}  // namespace avx2
namespace avx512 {
GH_SPLAT_TILE_KERNELS
}  // namespace avx512
#endif
#undef GH_SPLAT_TILE_KERNELS
#undef GH_SPLAT_PROJECT_KERNELS

}  // namespace gh::splat::internal
