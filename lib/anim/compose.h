// Human–object composition (seed 002, AvatarGO): a rigid object (any 3DGS PLY) held by a body part.
//   • Placement (Eq. 12): T = the centroid of the human Gaussians of the contact region (the body model's
//     part / sub labels stand in for AvatarGO's Lang-SAM mask), S from --object-size or from the object's
//     bounding box relative to the contact region's, R from --object-rotation: x' = T + S·R·(x − c_object).
//     R and the offset added to T are given in the contact region's frame at the rest pose (SMPL's zero pose,
//     the T-pose) and carried to the PLY's source pose by the region's rotation there (the chordal mean of
//     its vertices' LBS rotations), so one set of flags holds an object the same way whatever pose the PLY
//     was made in; `world_frame` takes them as world axes instead (the same for a PLY made at rest).
//   • Plain motion (Eq. 14): each object Gaussian's nearest canonical body vertex v gives the transform
//     M_i = A_v(t)·A_v(source)⁻¹; the object follows their rigid average — the chordal mean rotation (the
//     SO(3) projection of Σ R_i, R_i the polar factors) and the translation that carries the mean point.
//   • Optimised motion (Eq. 15–16): per frame a correction (δR, δT) of the plain transform, solved with Ceres
//     on a sample of object Gaussians: correspondence consistency w_ca·(X_i − M_i x_i) (AvatarGO's L_CA),
//     non-penetration w_pen·max(0, margin − φ(X_i)) with φ the posed body's signed distance (CGAL AABB tree;
//     the mesh is closed, the sign from the closest face's normal), and temporal smoothness w_smooth·(δ_t −
//     δ_{t−1}) to the previous frame's correction (frames are solved in order).
//   • Penetration measured per frame for both motions: the fraction of object Gaussian centres inside the
//     posed body, the maximum depth, and the contact distance (the closest object centre to the contact
//     region's vertices).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "anim/rig.h"
#include "io/gaussian_ply.h"
#include "splat/camera.h"

namespace gh::anim {

// A named contact region as a vertex mask over the body model: a hand, both hands, a foot, the face (sub
// labels), or a part (head, left_arm, …). Names are matched case-insensitively with spaces or underscores
// ("right hand"). Returns false for an unknown name.
bool ContactRegion(const body::BodyModel& model, const std::string& name, std::vector<uint8_t>* mask);

// AvatarGO's back-projection of a 2D mask (Eq. 11): w_i = Σ_u α_i(u)·T_i(u)·M(u), each Gaussian's share of
// the masked pixels in a render from `camera` (the mask must have the camera's size; M = the mean of its
// RGB). Computed as the renderer's colour gradient of Σ_u M(u)·C(u) with every colour at 0.5 (never clamped),
// so it is the compositing weight exactly.
std::vector<double> MaskWeights(const io::GaussianCloud& cloud, const splat::Camera& camera,
                                const std::vector<float>& mask);

// The closed posed body for signed distances (negative inside).
class BodySdf {
  public:
    BodySdf();
    ~BodySdf();
    void Build(const std::vector<double>& vertices, const body::RowMatrixX3i& faces);
    // Signed distance at p and its gradient (unit, pointing outward).
    double Distance(const Eigen::Vector3d& p, Eigen::Vector3d* gradient = nullptr) const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

struct ComposeOptions {
    std::string contact;           // region name (ContactRegion)
    double size = 0;               // metres, the object's largest extent; 0: relative
    double size_to_contact = 1.5;  // … to the contact region's largest extent
    Eigen::Vector3d rotation_deg = Eigen::Vector3d::Zero();  // R = Rz·Ry·Rx, degrees
    Eigen::Vector3d offset = Eigen::Vector3d::Zero();        // added to T, metres
    bool world_frame = false;  // rotation and offset in world axes, not the contact region's rest frame
    bool optimise = true;
    double w_ca = 1.0, w_pen = 300.0, w_smooth = 3.0;
    double margin = 0.005;  // metres kept between the object centres and the body surface
    int samples = 512;      // object Gaussians in the optimisation
    int iterations = 30;
};

struct PenetrationStats {
    double inside_fraction = 0;   // object centres inside the body
    double max_depth = 0;         // metres, 0 when none is inside
    double contact_distance = 0;  // metres, closest object centre to the contact region
};

struct RigidTransform {
    Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
    Eigen::Vector3d translation = Eigen::Vector3d::Zero();
};

class HeldObject {
  public:
    // `object` is placed once against the human at its source pose: `human_means` (the PLY's, N×3, its own
    // frame), `human_anchor` (each human Gaussian's body vertex, for the contact region's centroid),
    // `source` (the rig posed in the PLY's source pose) and `center` (the PLY's centre). `human_weights`
    // (optional, N): the centroid is their weighted mean (a back-projected mask) instead of the Gaussians
    // anchored on `contact_mask`. Throws InputError
    // naming `object_source` when the object is empty, UsageError/InputError from the caller for the region.
    HeldObject(const io::GaussianCloud& object, const std::string& object_source, const BodyRig& rig,
               const RigFrame& source, const Eigen::Vector3d& center, const std::vector<float>& human_means,
               const std::vector<int32_t>& human_anchor, const std::vector<uint8_t>& contact_mask,
               const ComposeOptions& options, const std::vector<double>& human_weights = {});
    ~HeldObject();

    // The placed object (in the PLY's frame at the source pose).
    const io::GaussianCloud& placed() const { return placed_; }
    int64_t size() const { return placed_.size(); }

    // One frame, in clip order (the smoothness term links each frame to the previous one): the plain
    // (Eq. 14) and optimised transforms of the placed object, and both penetration measures.
    struct FrameResult {
        RigidTransform plain, optimised;
        PenetrationStats plain_stats, optimised_stats;
    };
    FrameResult Step(const RigFrame& frame);

    // Applies a transform to the placed object: means N×3 and quaternions N×4 (w,x,y,z) into the buffers
    // (SH of degree ≥ 1 is not rotated here: see sh_out).
    void Apply(const RigidTransform& transform, float* means, float* quats, float* sh_out) const;

  private:
    PenetrationStats Measure(const RigidTransform& t, const BodySdf& sdf,
                             const std::vector<Eigen::Vector3d>& contact_points) const;

    const BodyRig* rig_;
    Eigen::Vector3d center_;
    io::GaussianCloud placed_;
    ComposeOptions options_;
    std::vector<uint8_t> contact_mask_;
    // Eq. 14 per distinct nearest vertex: its source transform's inverse, count and sum of object points.
    std::vector<int32_t> vertices_;
    std::vector<Affine34> vertex_src_inv_;
    std::vector<double> vertex_count_;
    std::vector<Eigen::Vector3d> vertex_sum_;
    Eigen::Vector3d object_mean_ = Eigen::Vector3d::Zero();
    // The optimisation's sample: world-space (uncentred) source positions and their vertex slot.
    std::vector<Eigen::Vector3d> sample_;
    std::vector<int32_t> sample_slot_;
    std::vector<Eigen::Vector3d> measure_points_;  // up to 4096 object centres, uncentred, for the stats
    double delta_prev_[6] = {0, 0, 0, 0, 0, 0};
    int64_t frames_ = 0;
};

}  // namespace gh::anim
