#include "anim/clip.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "body/pose_io.h"
#include "io/error.h"
#include "motion/inventory.h"
#include "motion/pose.h"
#include "motion/readers.h"

namespace gh::anim {
namespace {

Eigen::Quaterniond ToQuat(const double* aa) {
    const Eigen::Vector3d r(aa[0], aa[1], aa[2]);
    return Eigen::Quaterniond(body::AxisAngleToMatrix(r));
}

void FromQuat(const Eigen::Quaterniond& q, double* aa) {
    Eigen::AngleAxisd a(q.normalized());
    Eigen::Vector3d v = a.axis() * a.angle();
    if (!v.allFinite()) v.setZero();
    aa[0] = v.x();
    aa[1] = v.y();
    aa[2] = v.z();
}

}  // namespace

double Ease(double t) {
    t = std::clamp(t, 0.0, 1.0);
    return t * t * (3.0 - 2.0 * t);
}

body::BodyPose InterpolatePose(const body::BodyPose& a, const body::BodyPose& b, double t) {
    body::BodyPose out;
    if (t <= 0) t = 0;
    if (t >= 1) t = 1;
    for (int k = 0; k < body::kNumSmplJoints; ++k) {
        const Eigen::Quaterniond qa = ToQuat(&a.axis_angle[3 * k]), qb = ToQuat(&b.axis_angle[3 * k]);
        FromQuat(qa.slerp(t, qb), &out.axis_angle[3 * k]);  // Eigen's slerp takes the shorter arc
    }
    out.trans = (1 - t) * a.trans + t * b.trans;
    return out;
}

std::array<double, body::kSmplPoseDim> RelaxedPose(const std::string& actions_path) {
    const motion::ActionInventory inv = motion::LoadActionInventory(actions_path);
    std::array<double, body::kSmplPoseDim> pose{};
    for (int p = 0; p < body::kNumParts; ++p) {
        const motion::Primitive& rest = inv.primitives[inv.rest[p]];
        const motion::Primitive& def = inv.primitives[rest.definition];
        for (const motion::JointDistribution& d : def.joints) {
            const Eigen::Vector3d e =
                d.mean.cwiseMax(inv.limits[d.joint].lo).cwiseMin(inv.limits[d.joint].hi);
            Eigen::Vector3d aa = motion::EulerToAxisAngle(e);
            int joint = d.joint;
            if (rest.mirrored) {
                aa = motion::MirrorRotation(aa);
                joint = motion::MirrorJoint(joint);
            }
            for (int c = 0; c < 3; ++c) pose[3 * joint + c] = aa[c];
        }
    }
    return pose;
}

Clip LoadAmassClip(const std::string& path, double fps, int64_t max_frames, const body::BodyModel* model) {
    const motion::AmassSequence seq = motion::ReadAmass(path, model);
    if (seq.frames() == 0) throw InputError(path, "key 'poses'", "has no frames");
    Clip clip;
    clip.fps = fps;
    clip.upstream = io::ReadNpz(path, io::NpzUnsupported::kSkip);
    const double duration = (seq.frames() - 1) / seq.fps;
    int64_t count = static_cast<int64_t>(std::floor(duration * fps + 1e-9)) + 1;
    if (max_frames > 0) count = std::min(count, max_frames);
    auto pose_at = [&](int i) {
        body::BodyPose p;
        for (int c = 0; c < body::kSmplPoseDim; ++c) p.axis_angle[c] = seq.poses[i][c];
        p.trans = (seq.trans[i] - seq.trans[0]).cast<double>();
        return p;
    };
    clip.poses.reserve(count);
    for (int64_t k = 0; k < count; ++k) {
        const double s = std::min(k / fps * seq.fps, static_cast<double>(seq.frames() - 1));
        const int i0 = static_cast<int>(std::floor(s));
        const int i1 = std::min(i0 + 1, seq.frames() - 1);
        clip.poses.push_back(i0 == i1 ? pose_at(i0) : InterpolatePose(pose_at(i0), pose_at(i1), s - i0));
    }
    return clip;
}

Clip LoadPoseClip(const std::string& path, double fps, double seconds,
                  const std::array<double, body::kSmplPoseDim>& relaxed, int64_t max_frames, int64_t index) {
    Clip clip;
    clip.fps = fps;
    clip.upstream = io::ReadNpz(path);
    std::vector<body::BodyPose> keys = body::PosesFromNpz(clip.upstream);
    if (keys.empty()) throw InputError(path, "key 'poses'", "has no poses");
    if (index >= static_cast<int64_t>(keys.size()))
        throw InputError(path, "key 'poses'",
                         "has " + std::to_string(keys.size()) + " poses; --index " + std::to_string(index) +
                             " is out of range");
    if (index >= 0) keys = {keys[static_cast<size_t>(index)]};
    const Eigen::Vector3d t0 = keys[0].trans;
    for (auto& k : keys) {
        k.trans -= t0;
        k.betas.clear();
    }
    std::vector<body::BodyPose> path_keys;
    std::vector<double> hold;  // seconds to stay at each key before moving on
    if (keys.size() == 1) {
        body::BodyPose rest;
        rest.axis_angle = relaxed;
        path_keys = {rest, keys[0], rest};
        hold = {0, 0.5 * seconds, 0};
    } else {
        path_keys = keys;
        hold.assign(keys.size(), 0);
    }
    // Time line: segment i goes from key i to key i+1 over `seconds` after holding key i.
    std::vector<double> start(path_keys.size());
    double t = 0;
    for (size_t i = 0; i < path_keys.size(); ++i) {
        start[i] = t;
        t += hold[i] + (i + 1 < path_keys.size() ? seconds : 0);
    }
    // Frames at k/fps and one at the very end, so the clip closes on its last key.
    const double duration = t;
    int64_t count = static_cast<int64_t>(std::ceil(duration * fps - 1e-9)) + 1;
    if (max_frames > 0) count = std::min(count, max_frames);
    for (int64_t k = 0; k < count; ++k) {
        const double time = std::min(k / fps, duration);
        size_t i = 0;
        while (i + 1 < path_keys.size() && time >= start[i + 1]) ++i;
        if (i + 1 == path_keys.size()) {
            clip.poses.push_back(path_keys[i]);
            continue;
        }
        const double u = (time - start[i] - hold[i]) / seconds;
        clip.poses.push_back(u <= 0 ? path_keys[i]
                                    : InterpolatePose(path_keys[i], path_keys[i + 1], Ease(u)));
    }
    return clip;
}

}  // namespace gh::anim
