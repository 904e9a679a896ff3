// Per-Gaussian preprocessing: projection to a 2D splat (3DGS Eqs. 5–6, EWA, Mip-Splatting Eq. 10) and its
// transpose for the backward pass.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>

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

// One source for the math (project_lanes.inc), instantiated three ways: scalar lanes (double for the
// finite-difference tests, float where there is no SIMD), 4-wide SSE2 and 8-wide AVX2/FMA float vectors
// chosen at run time, as the tile kernels are.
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

// The vector lane types' TightBoxLanes: the tight box in double lanes, the float vector's two halves in turn.
#define GH_LANE_KERNELS                                                                                    \
    inline void TightBoxLanes(F a, F b, F c, F r2, F radius, F* r2m, F* half_x, F* half_y) {              \
        D m[2], hx[2], hy[2];                                                                              \
        TightHalfWidths<D>(LowD(a), LowD(b), LowD(c), LowD(r2), LowD(radius), &m[0], &hx[0], &hy[0]);      \
        TightHalfWidths<D>(HighD(a), HighD(b), HighD(c), HighD(r2), HighD(radius), &m[1], &hx[1], &hy[1]); \
        *r2m = JoinF(m[0], m[1]);                                                                          \
        *half_x = JoinF(hx[0], hx[1]);                                                                     \
        *half_y = JoinF(hy[0], hy[1]);                                                                     \
    }

// 4-wide baseline: SSE2 on x86-64 (the vector extensions map to NEON on other targets).
namespace sse {
#define GH_LANES 4
#include "splat/lanes_vec.inc"
#include "splat/sh_basis.inc"
#include "splat/project_lanes.inc"
GH_LANE_KERNELS
#undef GH_LANES
}  // namespace sse

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define GH_PROJECT_HAVE_AVX2 1
#pragma GCC push_options
#pragma GCC target("avx2,fma")
namespace avx2 {
#define GH_LANES 8
#include "splat/lanes_vec.inc"
#include "splat/sh_basis.inc"
#include "splat/project_lanes.inc"
GH_LANE_KERNELS
#undef GH_LANES
}  // namespace avx2
#pragma GCC pop_options
#endif

namespace {

// Gaussians per parallel task: whole vectors, so no task ends in a padded one.
constexpr int64_t kGrain = 1024;

template <typename S>
struct Kernels;

template <>
struct Kernels<double> {
    static void Preprocess(const GaussiansT<double>& g, const CameraS<double>& cam, const RenderOptions& o,
                           int degree, int64_t b, int64_t e, StateT<double>* st) {
        scalar::PreprocessLanes<double, double>(g, cam, o, degree, b, e, st);
    }
    static void Backward(const GaussiansT<double>& g, const CameraS<double>& cam, const RenderOptions& o,
                         const StateT<double>& st, const double* rg, const uint8_t* has, int64_t b, int64_t e,
                         GradsT<double>* gr) {
        scalar::BackwardIndices<double, double>(g, cam, o, st, rg, has, b, e, gr);
    }
};

template <>
struct Kernels<float> {
    static void Preprocess(const GaussiansT<float>& g, const CameraS<float>& cam, const RenderOptions& o,
                           int degree, int64_t b, int64_t e, StateT<float>* st) {
#ifdef GH_PROJECT_HAVE_AVX2
        if (UseAvx2()) return avx2::PreprocessLanes<avx2::F, float>(g, cam, o, degree, b, e, st);
#endif
        sse::PreprocessLanes<sse::F, float>(g, cam, o, degree, b, e, st);
    }
    static void Backward(const GaussiansT<float>& g, const CameraS<float>& cam, const RenderOptions& o,
                         const StateT<float>& st, const float* rg, const uint8_t* has, int64_t b, int64_t e,
                         GradsT<float>* gr) {
#ifdef GH_PROJECT_HAVE_AVX2
        if (UseAvx2()) return avx2::BackwardIndices<avx2::F, float>(g, cam, o, st, rg, has, b, e, gr);
#endif
        sse::BackwardIndices<sse::F, float>(g, cam, o, st, rg, has, b, e, gr);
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
    // 1. Each visible Gaussian's pairs summed in tile order: pair slots are grouped by Gaussian in depth order,
    // so this reads and writes sequentially.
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
                          Kernels<S>::Backward(g, cam, options, st, rank_grads, rank_has, range.begin() * kGrain,
                                               std::min(n, range.end() * kGrain), grads);
                      });
}

#define GH_INSTANTIATE(S)                                                                                      \
    template CameraS<S> ConvertCamera<S>(const Camera&);                                                       \
    template void Preprocess<S>(const GaussiansT<S>&, const CameraS<S>&, const RenderOptions&, int, StateT<S>*); \
    template void BackwardGaussians<S>(const GaussiansT<S>&, const CameraS<S>&, const RenderOptions&,          \
                                       const StateT<S>&, const S*, GradsT<S>*);
GH_INSTANTIATE(float)
GH_INSTANTIATE(double)
#undef GH_INSTANTIATE

}  // namespace gh::splat::internal
