// Adaptive density control (3DGS; seed 001's schedule: densify at 300…2100 every 300, prune-only at
// 2400…3300 every 300) that keeps every Gaussian bound to the body, so `animate` still works after
// refinement.
#pragma once

#include <cstdint>
#include <vector>

#include "body/body_model.h"
#include "io/gaussian_ply.h"
#include "splat/camera.h"
#include "splat/rasterize.h"

namespace gh::refine {

struct DensifyOptions {
    int64_t densify_from = 300, densify_until = 2100, densify_every = 300;
    int64_t prune_from = 2400, prune_until = 3300, prune_every = 300;
    double grad_threshold = 2e-4;  // mean view-space positional gradient (NDC units, as 3DGS) to densify
    double percent_dense = 0.01;   // clone at most this × scene extent in scale, split above it
    double min_opacity = 0.05;     // prune below (after sigmoid)
    double prune_scale = 0.008;    // prune-only steps: remove a largest scale above this × extent …
    double min_prune_scale = 0;  // … and above this (metres): the loop sets 4 × the starting median largest
                                 // scale, since seed 001's 0.008 assumes 100K Gaussians (a 6,890-Gaussian
                                 // body starts with scales above it)
    int64_t max_gaussians = 2'000'000;
    // At most this fraction of the Gaussians is cloned or split per step, the largest gradients first: the
    // 3DGS threshold is calibrated for its L1 image loss, while an SDS gradient's scale follows the guidance
    // scale and w(t), so without a cap one step can double the set.
    double max_fraction = 0.1;

    bool DensifyAt(int64_t iteration) const;  // iteration counted from 1
    bool PruneOnlyAt(int64_t iteration) const;
};

// Accumulates each Gaussian's view-space positional gradient norm over the views where it got a gradient.
class DensifyStats {
  public:
    void Reset(int64_t count);
    // After RenderViewsBackward: per view, |dL/d(mean in NDC)| ≈ (W/2)·(z/f)·|in-plane part of R·dL/dμ| — the
    // in-plane camera-space gradient carried back through the projection's Jacobian.
    void Add(const splat::GaussianView& gaussians, const std::vector<splat::Camera>& cameras,
             const splat::ViewBatch& batch);
    std::vector<double> MeanGradient() const;
    int64_t size() const { return static_cast<int64_t>(sum_.size()); }

  private:
    std::vector<double> sum_;
    std::vector<int32_t> count_;
};

// The bound body surface, for giving new Gaussians their face, barycentrics and offset.
struct BodySurface {
    body::RowMatrixX3d vertices;
    body::RowMatrixX3i faces;
};

struct DensifyReport {
    int64_t cloned = 0, split = 0, pruned = 0, before = 0, after = 0;
};

// One densify (clone small, split large, then prune transparent) or prune-only step on `cloud`. New
// Gaussians get a binding from the closest point of `surface` (when given; otherwise they inherit their
// parent's face and barycentrics with the offset updated along the face normal — which needs the surface too,
// so without it the parent's binding is copied as is). `keep` (rows of the old cloud kept, in order) and
// `appended` describe the change for the optimiser (optim::Adam::Reindex). `rng_seed` drives the split
// samples.
DensifyReport Densify(const DensifyOptions& options, bool prune_only, const std::vector<double>& mean_grad,
                      double extent, const BodySurface* surface, uint64_t rng_seed, io::GaussianCloud* cloud,
                      std::vector<uint8_t>* keep, int64_t* appended);

// Rebinds points to their closest point on the surface (face, barycentrics b0/b1, signed offset along the
// face normal (b − a) × (c − a), normalised): the inverse of smpl2gs's placement.
void BindToSurface(const BodySurface& surface, const std::vector<Eigen::Vector3d>& points,
                   std::vector<int32_t>* face, std::vector<float>* b0, std::vector<float>* b1,
                   std::vector<float>* offset);

// The point a binding places: b0·a + b1·b + (1 − b0 − b1)·c + offset·n.
Eigen::Vector3d BoundPosition(const BodySurface& surface, int32_t face, float b0, float b1, float offset);

}  // namespace gh::refine
