// CPU Gaussian-splat rasteriser (3DGS, Kerbl et al. 2023, Eqs. 2–6 for the projection and compositing; EWA
// splatting, Zwicker et al. 2002, for the local affine approximation; Mip-Splatting, Yu et al. 2024, Eq. 10
// for the antialiased opacity compensation). Constants as INRIA / gsplat (DESIGN.md §4).
//
// This file runs the stages: preprocess (project.cpp, parallel over Gaussians) → binning (binning.cpp: radix
// sort by depth, counting sort into 16×16 tiles) → per-tile compositing (tiles.cpp + tile_kernels.inc,
// parallel over tiles). Backward: per tile back to front, per (tile, Gaussian) pair partial sums written to
// that pair's own slot, then reduced per Gaussian in tile order, so gradients are bit-identical for any
// thread count. The stages share the record layout of rasterize_internal.h.
#include "splat/rasterize.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>
#include <type_traits>

#include "io/error.h"
#include "splat/rasterize_internal.h"
#include "splat/sh.h"

namespace gh::splat {

using internal::GaussiansT;
using internal::GradImagesT;
using internal::GradsT;
using internal::ImagesT;
using internal::StateT;

RenderState::RenderState() : impl_(std::make_unique<Impl>()) {}
RenderState::~RenderState() = default;
RenderState::RenderState(RenderState&&) noexcept = default;
RenderState& RenderState::operator=(RenderState&&) noexcept = default;

GaussianView ViewOf(const io::GaussianCloud& cloud) {
    GaussianView view;
    view.count = cloud.size();
    view.sh_degree = cloud.sh_degree;
    view.means = cloud.means.data();
    view.log_scales = cloud.log_scales.data();
    view.quats = cloud.quats.data();
    view.opacities = cloud.opacities.data();
    view.sh = cloud.sh.data();
    return view;
}

void GaussianGradients::Resize(int64_t count, int sh_degree) {
    const size_t n = static_cast<size_t>(std::max<int64_t>(count, 0));
    const size_t k = static_cast<size_t>(NumShCoeffs(sh_degree));
    means.assign(n * 3, 0.f);
    log_scales.assign(n * 3, 0.f);
    quats.assign(n * 4, 0.f);
    opacities.assign(n, 0.f);
    sh.assign(n * k * 3, 0.f);
}

namespace {

int EvaluatedDegree(int view_degree, const RenderOptions& options) {
    return options.sh_degree < 0 ? view_degree : std::min(options.sh_degree, view_degree);
}

}  // namespace

namespace internal {

template <typename S>
void RenderT(const GaussiansT<S>& gaussians, const Camera& camera, const RenderOptions& options,
             ImagesT<S>* out, StateT<S>* state, StateT<S>* scratch) {
    StateT<S> local;
    StateT<S>* st = state ? state : scratch ? scratch : &local;
    const int width = std::max(camera.width, 0), height = std::max(camera.height, 0);
    const size_t pixels = static_cast<size_t>(width) * height;
    out->width = width;
    out->height = height;
    // Every pixel is written by its tile below: buffers are resized, never filled, so a caller that renders
    // into the same RenderOutput every frame pays no allocation and no zeroing.
    out->rgb.resize(pixels * 3);
    out->alpha.resize(pixels);
    out->depth.resize(options.depth_outputs ? pixels : 0);
    out->depth_expected.resize(options.depth_outputs ? pixels : 0);
    st->width = width;
    st->height = height;
    st->tiles_x = (width + kTileSize - 1) / kTileSize;
    st->tiles_y = (height + kTileSize - 1) / kTileSize;
    st->count = std::max<int64_t>(gaussians.count, 0);
    st->sh_degree = EvaluatedDegree(gaussians.sh_degree, options);
    // The state's per-pixel arrays, tile-major (see StateT): likewise never filled. Without a caller's state
    // nothing reads them: not even allocated.
    const bool write_state = state != nullptr;
    if (write_state) {
        const size_t tile_pixels = static_cast<size_t>(st->tiles_x) * st->tiles_y * kTileSize * kTileSize;
        st->final_t.resize(tile_pixels);
        st->weight_sum.resize(tile_pixels);
        st->depth.resize(tile_pixels);
        st->last.resize(tile_pixels);
    }
    const S background[3] = {static_cast<S>(options.background[0]), static_cast<S>(options.background[1]),
                             static_cast<S>(options.background[2])};
    const CameraS<S> cam = ConvertCamera<S>(camera);
    const bool camera_ok = width > 0 && height > 0 && std::isfinite(camera.fx) && std::isfinite(camera.fy) &&
                           camera.fx > 0 && camera.fy > 0 && camera.world_to_camera.allFinite();
    if (camera_ok) {
        Preprocess<S>(gaussians, cam, options, st->sh_degree, st);
    } else {
        st->status.assign(static_cast<size_t>(st->count), kCulled);
        st->splats.resize(static_cast<size_t>(st->count));
    }
    out->num_visible = 0;
    out->num_skipped_invalid = 0;
    for (uint8_t s : st->status) {
        out->num_visible += s == kVisible;
        out->num_skipped_invalid += s == kInvalid;
    }
    BinTiles<S>(st);
    tbb::parallel_for(tbb::blocked_range<int>(0, st->tiles_x * st->tiles_y, 1),
                      [&](const tbb::blocked_range<int>& range) {
                          for (int t = range.begin(); t < range.end(); ++t) {
                              ForwardTile<S>(t, background, write_state, st, out);
                          }
                      });
}

template <typename S>
void RenderBackwardT(const GaussiansT<S>& gaussians, const Camera& camera, const RenderOptions& options,
                     const StateT<S>& st, const GradImagesT<S>& grad_output, GradsT<S>* grads) {
    const int64_t n = std::max<int64_t>(gaussians.count, 0);
    const size_t k_stored = static_cast<size_t>(NumShCoeffs(gaussians.sh_degree));
    auto ensure = [](std::vector<S>* v, size_t size) {
        if (v->empty()) v->assign(size, S(0));
    };
    ensure(&grads->means, n * 3);
    ensure(&grads->log_scales, n * 3);
    ensure(&grads->quats, n * 4);
    ensure(&grads->opacities, n);
    ensure(&grads->sh, n * k_stored * 3);
    if (st.count != n || st.order.empty()) return;
    const S background[3] = {static_cast<S>(options.background[0]), static_cast<S>(options.background[1]),
                             static_cast<S>(options.background[2])};
    const int64_t num_pairs = static_cast<int64_t>(st.tile_entries.size());
    // Every slot is written by its tile (zeros past the tile's last contributor): no fill here.
    // Scratch kept in the state (grown, never shrunk or filled), so an optimisation loop allocates nothing.
    if (st.pair_grads.size() < static_cast<size_t>(num_pairs) * kPairGrads) {
        st.pair_grads.resize(static_cast<size_t>(num_pairs) * kPairGrads);
    }
    S* const pair_grads = st.pair_grads.data();
    tbb::parallel_for(tbb::blocked_range<int>(0, st.tiles_x * st.tiles_y, 1),
                      [&](const tbb::blocked_range<int>& range) {
                          for (int t = range.begin(); t < range.end(); ++t) {
                              BackwardTile<S>(t, background, st, grad_output, pair_grads);
                          }
                      });
    BackwardGaussians<S>(gaussians, ConvertCamera<S>(camera), options, st, pair_grads, grads);
}

template void RenderT<float>(const GaussiansT<float>&, const Camera&, const RenderOptions&, ImagesT<float>*,
                             StateT<float>*, StateT<float>*);
template void RenderT<double>(const GaussiansT<double>&, const Camera&, const RenderOptions&,
                              ImagesT<double>*, StateT<double>*, StateT<double>*);
template void RenderBackwardT<float>(const GaussiansT<float>&, const Camera&, const RenderOptions&,
                                     const StateT<float>&, const GradImagesT<float>&, GradsT<float>*);
template void RenderBackwardT<double>(const GaussiansT<double>&, const Camera&, const RenderOptions&,
                                      const StateT<double>&, const GradImagesT<double>&, GradsT<double>*);

}  // namespace internal

namespace {

GaussiansT<float> ToInternal(const GaussianView& view) {
    GaussiansT<float> g;
    g.count = view.count;
    g.sh_degree = view.sh_degree;
    g.means = view.means;
    g.log_scales = view.log_scales;
    g.quats = view.quats;
    g.opacities = view.opacities;
    g.sh = view.sh;
    return g;
}

}  // namespace

void Render(const GaussianView& gaussians, const Camera& camera, const RenderOptions& options,
            RenderState* state, RenderOutput* out) {
    // The kernels write internal::ImagesT; the caller's buffers are swapped in and out (no copies).
    ImagesT<float> images;
    images.rgb.swap(out->rgb);
    images.alpha.swap(out->alpha);
    images.depth.swap(out->depth);
    images.depth_expected.swap(out->depth_expected);
    internal::RenderT<float>(ToInternal(gaussians), camera, options, &images,
                             state ? &state->impl().state : nullptr,
                             state ? nullptr : &out->scratch.state().impl().state);
    out->width = images.width;
    out->height = images.height;
    out->rgb.swap(images.rgb);
    out->alpha.swap(images.alpha);
    out->depth.swap(images.depth);
    out->depth_expected.swap(images.depth_expected);
    out->num_visible = images.num_visible;
    out->num_skipped_invalid = images.num_skipped_invalid;
}

RenderOutput Render(const GaussianView& gaussians, const Camera& camera, const RenderOptions& options,
                    RenderState* state) {
    RenderOutput out;
    Render(gaussians, camera, options, state, &out);
    return out;
}

void RenderBackward(const GaussianView& gaussians, const Camera& camera, const RenderOptions& options,
                    const RenderState& state, const RenderGradients& grad_output, GaussianGradients* grads) {
    const size_t pixels = static_cast<size_t>(std::max(camera.width, 0)) * std::max(camera.height, 0);
    auto pick = [&](const std::vector<float>& v, size_t channels, const char* name) -> const float* {
        if (v.empty()) return nullptr;
        if (v.size() != pixels * channels) {
            throw Error(std::string("RenderBackward: gradient image '") + name + "' has " +
                        std::to_string(v.size()) + " values, expected " + std::to_string(pixels * channels));
        }
        return v.data();
    };
    GradImagesT<float> g;
    g.rgb = pick(grad_output.rgb, 3, "rgb");
    g.alpha = pick(grad_output.alpha, 1, "alpha");
    g.depth = pick(grad_output.depth, 1, "depth");
    g.depth_expected = pick(grad_output.depth_expected, 1, "depth_expected");
    GradsT<float> out;
    out.means.swap(grads->means);
    out.log_scales.swap(grads->log_scales);
    out.quats.swap(grads->quats);
    out.opacities.swap(grads->opacities);
    out.sh.swap(grads->sh);
    internal::RenderBackwardT<float>(ToInternal(gaussians), camera, options, state.impl().state, g, &out);
    grads->means.swap(out.means);
    grads->log_scales.swap(out.log_scales);
    grads->quats.swap(out.quats);
    grads->opacities.swap(out.opacities);
    grads->sh.swap(out.sh);
}

void RenderViews(const GaussianView& gaussians, const std::vector<Camera>& cameras,
                 const RenderOptions& options, ViewBatch* batch) {
    batch->states.resize(cameras.size());
    batch->outputs.resize(cameras.size());
    tbb::parallel_for(size_t{0}, cameras.size(), [&](size_t v) {
        Render(gaussians, cameras[v], options, &batch->states[v], &batch->outputs[v]);
    });
}

void RenderViewsBackward(const GaussianView& gaussians, const std::vector<Camera>& cameras,
                         const RenderOptions& options, const std::vector<RenderGradients>& grad_outputs,
                         ViewBatch* batch, GaussianGradients* grads) {
    const size_t views = cameras.size();
    if (grad_outputs.size() != views || batch->states.size() != views) {
        throw Error("RenderViewsBackward: " + std::to_string(views) + " cameras but " +
                    std::to_string(grad_outputs.size()) + " gradient images and " +
                    std::to_string(batch->states.size()) + " rendered views");
    }
    const int64_t n = std::max<int64_t>(gaussians.count, 0);
    if (grads->means.empty()) grads->Resize(n, gaussians.sh_degree);
    const size_t k = static_cast<size_t>(NumShCoeffs(gaussians.sh_degree));
    const size_t un = static_cast<size_t>(n);
    if (grads->means.size() != un * 3 || grads->log_scales.size() != un * 3 ||
        grads->quats.size() != un * 4 || grads->opacities.size() != un || grads->sh.size() != un * k * 3) {
        throw Error("RenderViewsBackward: the gradient buffers are sized for another Gaussian set (" +
                    std::to_string(grads->means.size() / 3) + " means for " + std::to_string(n) +
                    " Gaussians)");
    }
    batch->view_grads.resize(views);
    tbb::parallel_for(size_t{0}, views, [&](size_t v) {
        GaussianGradients& g = batch->view_grads[v];
        if (g.means.size() != static_cast<size_t>(n) * 3) {
            g.Resize(n, gaussians.sh_degree);
        } else {
            for (auto* a : {&g.means, &g.log_scales, &g.quats, &g.opacities, &g.sh}) {
                std::fill(a->begin(), a->end(), 0.f);
            }
        }
        RenderBackward(gaussians, cameras[v], options, batch->states[v], grad_outputs[v], &g);
    });
    // Ordered sum over views, in parallel over parameters.
    auto sum = [&](std::vector<float> GaussianGradients::*member) {
        std::vector<float>& dst = grads->*member;
        tbb::parallel_for(tbb::blocked_range<size_t>(0, dst.size(), 16384),
                          [&](const tbb::blocked_range<size_t>& r) {
                              for (size_t v = 0; v < views; ++v) {
                                  const std::vector<float>& src = batch->view_grads[v].*member;
                                  for (size_t i = r.begin(); i < r.end(); ++i) dst[i] += src[i];
                              }
                          });
    };
    sum(&GaussianGradients::means);
    sum(&GaussianGradients::log_scales);
    sum(&GaussianGradients::quats);
    sum(&GaussianGradients::opacities);
    sum(&GaussianGradients::sh);
}

}  // namespace gh::splat
