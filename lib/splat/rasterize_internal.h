// Internals of the rasteriser shared by rasterize.cpp and the tests: the kernel is templated on the scalar
// type (float in production, double for finite-difference gradient checks); both are instantiated in
// rasterize.cpp.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "splat/camera.h"
#include "splat/kernel_types.h"
#include "splat/rasterize.h"

namespace gh::splat::internal {

// exp for x ≤ 0 in the scalar (double) tile loops; the float kernels' vector version is in tile_kernels.inc.
inline double ExpNonPositive(double x) { return std::exp(x > 0.0 ? 0.0 : x); }

// ---- Stages (each in its own file) ----

// project.cpp: the camera in the kernels' scalar type; every Gaussian's projection into st->status and
// st->splats (parallel, SIMD across Gaussians); the per-Gaussian half of the backward pass: each visible
// Gaussian's pair gradients summed in tile order and chained back to its parameters (+=).
template <typename S>
CameraS<S> ConvertCamera(const Camera& camera);
template <typename S>
void Preprocess(const GaussiansT<S>& g, const CameraS<S>& cam, const RenderOptions& options, int degree,
                StateT<S>* st);
template <typename S>
void BackwardGaussians(const GaussiansT<S>& g, const CameraS<S>& cam, const RenderOptions& options,
                       const StateT<S>& st, const S* pair_grads, GradsT<S>* grads);

// binning.cpp: visible Gaussians in depth order, then into tiles (tile-major, depth order within a tile).
template <typename S>
void BinTiles(StateT<S>* st);

// tiles.cpp: front-to-back compositing of one tile; back-to-front per-pair partial derivatives of one tile.
template <typename S>
void ForwardTile(int tile, const S background[3], bool write_state, StateT<S>* st, ImagesT<S>* out);
template <typename S>
void BackwardTile(int tile, const S background[3], const StateT<S>& st, const GradImagesT<S>& grad_out,
                  S* pair_grads);
// The float specialisations run the vector kernels of simd::ActiveIsa() (kernel_types.h).
template <>
void ForwardTile<float>(int tile, const float background[3], bool write_state, StateT<float>* st,
                        ImagesT<float>* out);
template <>
void BackwardTile<float>(int tile, const float background[3], const StateT<float>& st,
                         const GradImagesT<float>& grad_out, float* pair_grads);

// With `state`, it is filled for the backward pass; without one, `scratch` (if given) is used as working
// memory and nothing is kept for a backward pass.
template <typename S>
void RenderT(const GaussiansT<S>& gaussians, const Camera& camera, const RenderOptions& options,
             ImagesT<S>* out, StateT<S>* state, StateT<S>* scratch = nullptr);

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
