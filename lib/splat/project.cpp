// Per-Gaussian preprocessing: projection to a 2D splat (3DGS Eqs. 5–6, EWA, Mip-Splatting Eq. 10) and its
// transpose for the backward pass.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>

#include "simd/isa.h"
#include "splat/lanes.h"
#include "splat/rasterize_internal.h"
#include "splat/sh.h"

namespace gh::splat::internal {

template <typename S>
CameraS<S> ConvertCamera(const Camera& camera) {
    CameraS<S> cam;
    const Eigen::Matrix3d rot = camera.rotation();
    const Eigen::Vector3d trans = camera.translation();
    const Eigen::Vector3d center = camera.center();
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) cam.rot[r * 3 + c] = static_cast<S>(rot(r, c));
        cam.trans[r] = static_cast<S>(trans(r));
        cam.center[r] = static_cast<S>(center(r));
    }
    cam.fx = static_cast<S>(camera.fx);
    cam.fy = static_cast<S>(camera.fy);
    cam.cx = static_cast<S>(camera.cx);
    cam.cy = static_cast<S>(camera.cy);
    // tan(fov/2) = W / (2 fx): computed here rather than through Camera::fov_x (camera.cpp).
    cam.lim_x = static_cast<S>(kFovClamp * camera.width / (2.0 * camera.fx));
    cam.lim_y = static_cast<S>(kFovClamp * camera.height / (2.0 * camera.fy));
    cam.width = camera.width;
    cam.height = camera.height;
    return cam;
}

// One source for the math (project_lanes.inc), instantiated for scalar lanes here (double for the
// finite-difference tests) and for float vectors once per ISA level by kernels.inc (4-wide baseline, 8-wide
// AVX2/FMA), chosen at run time as the tile kernels are.
namespace scalar {
constexpr int kLaneCount = 1;
#include "splat/sh_basis.inc"
template <typename LD>
void TightHalfWidths(LD ka, LD kb, LD kc, LD r2, LD radius, LD* r2m_out, LD* half_x, LD* half_y);
template <typename L>
void TightBoxLanes(L a, L b, L c, L r2, L radius, L* r2m, L* half_x, L* half_y) {
    double m, hx, hy;
    TightHalfWidths<double>(a, b, c, r2, radius, &m, &hx, &hy);
    *r2m = static_cast<L>(m);
    *half_x = static_cast<L>(hx);
    *half_y = static_cast<L>(hy);
}
#include "splat/project_lanes.inc"
}  // namespace scalar

namespace {

// Gaussians per parallel task: whole vectors, so no task ends in a padded one.
constexpr int64_t kGrain = 1024;

template <typename S>
struct Kernels;

ProjectOptions ProjectOptionsOf(const RenderOptions& o) {
    return ProjectOptions{o.near_plane, o.antialiased};
}

template <>
struct Kernels<double> {
    static void Preprocess(const GaussiansT<double>& g, const CameraS<double>& cam, const RenderOptions& o,
                           int degree, int64_t b, int64_t e, StateT<double>* st) {
        scalar::PreprocessLanes<double, double>(g, cam, ProjectOptionsOf(o), degree, b, e, st);
    }
    static void Backward(const GaussiansT<double>& g, const CameraS<double>& cam, const RenderOptions& o,
                         const StateT<double>& st, const double* rg, const uint8_t* has, int64_t b, int64_t e,
                         GradsT<double>* gr) {
        scalar::BackwardIndices<double, double>(g, cam, ProjectOptionsOf(o), st, rg, has, b, e, gr);
    }
};

// Float: the vector kernels of the library's ISA level (AVX-512 runs the 8-wide AVX2 projection).
template <>
struct Kernels<float> {
    static void Preprocess(const GaussiansT<float>& g, const CameraS<float>& cam, const RenderOptions& o,
                           int degree, int64_t b, int64_t e, StateT<float>* st) {
#if defined(__x86_64__)
        if (simd::ActiveIsa() != simd::Isa::kBaseline) {
            return avx2::PreprocessRangeF(g, cam, ProjectOptionsOf(o), degree, b, e, st);
        }
#endif
        baseline::PreprocessRangeF(g, cam, ProjectOptionsOf(o), degree, b, e, st);
    }
    static void Backward(const GaussiansT<float>& g, const CameraS<float>& cam, const RenderOptions& o,
                         const StateT<float>& st, const float* rg, const uint8_t* has, int64_t b, int64_t e,
                         GradsT<float>* gr) {
#if defined(__x86_64__)
        if (simd::ActiveIsa() != simd::Isa::kBaseline) {
            return avx2::BackwardRangeF(g, cam, ProjectOptionsOf(o), st, rg, has, b, e, gr);
        }
#endif
        baseline::BackwardRangeF(g, cam, ProjectOptionsOf(o), st, rg, has, b, e, gr);
    }
};

}  // namespace

template <typename S>
void Preprocess(const GaussiansT<S>& g, const CameraS<S>& cam, const RenderOptions& options, int degree,
                StateT<S>* st) {
    const int64_t n = g.count;
    st->status.assign(static_cast<size_t>(n), kCulled);
    st->splats.resize(static_cast<size_t>(n));
    tbb::parallel_for(tbb::blocked_range<int64_t>(0, (n + kGrain - 1) / kGrain),
                      [&](const tbb::blocked_range<int64_t>& range) {
                          Kernels<S>::Preprocess(g, cam, options, degree, range.begin() * kGrain,
                                                 std::min(n, range.end() * kGrain), st);
                      });
}

template <typename S>
void BackwardGaussians(const GaussiansT<S>& g, const CameraS<S>& cam, const RenderOptions& options,
                       const StateT<S>& st, const S* pair_grads, GradsT<S>* grads) {
    // 1. Each visible Gaussian's pairs summed in tile order: pair slots are grouped by Gaussian in depth
    // order, so this reads and writes sequentially.
    const int64_t m = static_cast<int64_t>(st.order.size());
    st.rank_grads.resize(static_cast<size_t>(m) * kPairGrads);
    st.rank_has.resize(static_cast<size_t>(m));
    S* const rank_grads = st.rank_grads.data();
    uint8_t* const rank_has = st.rank_has.data();
    const int64_t* const offsets = st.pair_offsets.data();
    tbb::parallel_for(tbb::blocked_range<int64_t>(0, m, 4096), [&](const tbb::blocked_range<int64_t>& range) {
        for (int64_t r = range.begin(); r < range.end(); ++r) {
            S sums[kPairGrads] = {};
            bool nonzero = false;
            for (int64_t pair = offsets[r]; pair < offsets[r + 1]; ++pair) {
                const S* src = pair_grads + pair * kPairGrads;
                for (int k = 0; k < kPairGrads; ++k) {
                    sums[k] += src[k];
                    nonzero = nonzero || src[k] != S(0);
                }
            }
            std::copy(sums, sums + kPairGrads, rank_grads + r * kPairGrads);
            rank_has[r] = nonzero;
        }
    });
    // 2. The chain to the parameters, in index order.
    const int64_t n = st.count;
    tbb::parallel_for(tbb::blocked_range<int64_t>(0, (n + kGrain - 1) / kGrain),
                      [&](const tbb::blocked_range<int64_t>& range) {
                          Kernels<S>::Backward(g, cam, options, st, rank_grads, rank_has,
                                               range.begin() * kGrain, std::min(n, range.end() * kGrain),
                                               grads);
                      });
}

#define GH_INSTANTIATE(S)                                                                             \
    template CameraS<S> ConvertCamera<S>(const Camera&);                                              \
    template void Preprocess<S>(const GaussiansT<S>&, const CameraS<S>&, const RenderOptions&, int,   \
                                StateT<S>*);                                                          \
    template void BackwardGaussians<S>(const GaussiansT<S>&, const CameraS<S>&, const RenderOptions&, \
                                       const StateT<S>&, const S*, GradsT<S>*);
GH_INSTANTIATE(float)
GH_INSTANTIATE(double)
#undef GH_INSTANTIATE

}  // namespace gh::splat::internal
