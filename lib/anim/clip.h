// Motion for `animate`: a clip of body poses at a fixed frame rate, from an AMASS-style motion.npz (resampled
// to the output rate), from one pose.npz pose (relaxed pose → the pose → relaxed pose, eased) or from several
// (keyframes), with per-joint quaternion slerp between samples.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "body/body_model.h"
#include "io/npz.h"

namespace gh::anim {

struct Clip {
    double fps = 30;
    std::vector<body::BodyPose> poses;  // axis-angle and trans per frame (betas left empty)
    io::Npz upstream;                   // the motion / pose file's keys, carried into seq.npz
};

// Per-joint quaternion slerp of the 24 rotations (shortest arc) and a linear blend of trans, t in [0, 1].
body::BodyPose InterpolatePose(const body::BodyPose& a, const body::BodyPose& b, double t);

// Smooth ease in/out on [0, 1] (3t² − 2t³: zero velocity at both ends).
double Ease(double t);

// "Do nothing" for all six parts (DESIGN §3): the rest entries of the action inventory (data/motion/
// actions.json; arms hanging, legs straight), their Euler means without spread.
std::array<double, body::kSmplPoseDim> RelaxedPose(const std::string& actions_path = "");

// An AMASS motion.npz (motion::ReadAmass: SMPL (T,72) / SMPL-H (T,156) / SMPL-X (T,165), Z-up converted to
// the Y-up world), resampled from its `mocap_framerate` to `fps` (frames at k/fps for every k with k/fps ≤
// the clip's last sample time; slerp between the two nearest source frames). `max_frames` > 0 keeps at most
// that many. Throws InputError naming the file and key (wrong shapes, NaN, no frames, a missing frame rate).
// `model` (optional; else the default) gives the pelvis rest joint the Z-up conversion turns about.
Clip LoadAmassClip(const std::string& path, double fps, int64_t max_frames,
                   const body::BodyModel* model = nullptr);

// A pose.npz: one pose → `relaxed` eased into it over `seconds`, held for half of that, eased back; N poses →
// keyframes 0 … N−1, `seconds` apart, eased. Frames at k/fps plus one at the end (the clip closes on its last
// key). trans is taken relative to the first pose. `index` ≥ 0 takes only that pose of the N (a motiongen
// --samples batch), as if the file held one.
Clip LoadPoseClip(const std::string& path, double fps, double seconds,
                  const std::array<double, body::kSmplPoseDim>& relaxed, int64_t max_frames,
                  int64_t index = -1);

}  // namespace gh::anim
