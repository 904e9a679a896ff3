// animate: skin a Gaussian PLY with a motion and render the frames (the tool's testable entry point;
// tools/animate is its CLI). Interface: DESIGN.md §6; docs/tools/animate.md.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "anim/compose.h"
#include "anim/skinning.h"
#include "io/image.h"

namespace gh::anim {

struct AnimateOptions {
    std::string input;        // Gaussian PLY
    std::string output_dir;   // frames folder (published all at once)
    std::string motion_path;  // AMASS-style motion.npz …
    std::string pose_path;    // … or a pose.npz (one pose: in and back out; several: keyframes)
    int64_t pose_index = -1;  // ≥ 0: only that pose of the pose.npz (in and back out)
    std::string body_path;    // empty: the PLY's `body` comment if that file exists, else the default search
    std::string source_pose;  // the pose the PLY was made in (default: its `pose` comment)
    int64_t source_index = 0;
    std::string actions_path;  // the action inventory (relaxed pose); empty: the default search

    double fps = 30;
    int64_t max_frames = 0;  // 0: the whole clip
    double seconds = 1.0;    // pose.npz: seconds per transition
    SkinningMode skinning = SkinningMode::kAuto;
    bool rotate_sh = true;

    // Cameras: a fixed or orbiting camera (DESIGN §3) looking at the body, or a cameras.json (one camera, or
    // one per frame).
    int width = 512, height = 512;
    double azimuth = 0, elevation = 10, radius = 3.2, fov = 40;
    double orbit_degrees = 0;  // azimuth turned over the whole clip
    bool follow = false;       // look at each frame's body centre (default: the first frame's)
    bool has_look_at = false;
    Eigen::Vector3d look_at = Eigen::Vector3d::Zero();
    std::string cameras_path;
    Eigen::Vector3d background = Eigen::Vector3d::Zero();
    io::Transfer transfer = io::Transfer::kLinear;

    // A held object (AvatarGO): any 3DGS PLY, the contact region from parts.npz's `contact_part` or named.
    std::string object_path;
    std::string parts_path;
    std::string contact_mask;     // a mask of the frontal view (Eq. 11), instead of a named region
    double mask_threshold = 0.5;  // keep Gaussians with w_i ≥ this × the largest w
    ComposeOptions compose;       // compose.contact: --contact

    bool write_png = true;
    bool write_depth = false;  // NNNN_depth.exr
    std::string video;         // MP4
    std::string export_npz;    // seq.npz

    void Check() const;  // throws UsageError
};

struct AnimateResult {
    int64_t frames = 0;
    int64_t gaussians = 0;
    int64_t bound = 0, nearest = 0;  // Gaussians skinned by binding / by nearest vertex
    double skin_ms = 0;              // mean skinning time per frame
    double render_ms = 0;            // mean render time per frame
    // With an object: penetration over the clip, plain (Eq. 14) and optimised (overall figures as in
    // penetration.json: mean inside fraction, max depth, max contact distance).
    PenetrationStats plain, optimised;
};

AnimateResult RunAnimate(const AnimateOptions& options);

// What a PLY says about where it came from (smpl2gs's header comments).
struct PlyOrigin {
    Eigen::Vector3d center = Eigen::Vector3d::Zero();
    std::string body;       // `body PATH`
    std::string pose_file;  // `pose FILE index I` (empty for `pose rest` or no comment)
    int64_t pose_index = 0;
    std::optional<body::BodyPose> source_pose;  // `source_pose …`: the values themselves (preferred)
};
PlyOrigin ParsePlyOrigin(const std::vector<std::string>& comments, const std::string& source);

// A path from a PLY comment: as written if that file exists, else relative to the PLY's folder; "" if
// neither.
std::string FindBeside(const std::string& path, const std::string& ply);

// The pose the PLY `ply` was made in: pose `override_index` of `override_path` when given (--source-pose);
// else the header's `source_pose` values; else pose `pose_index` of its `pose FILE` comment (found with
// FindBeside); else the rest pose. Throws InputError naming the PLY's comment (`hint` appended) when that
// file cannot be read, or the pose file's `poses` when the index is out of range.
body::BodyPose SourcePose(const PlyOrigin& origin, const std::string& ply, const std::string& override_path,
                          int64_t override_index, const std::string& hint = "");

}  // namespace gh::anim
