#include "view/scene.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "anim/animate.h"
#include "anim/clip.h"
#include "anim/rig.h"
#include "anim/skinning.h"
#include "body/body_gaussians.h"
#include "body/body_model.h"
#include "body/pose_io.h"
#include "cli/log.h"
#include "io/error.h"
#include "io/gaussian_ply.h"
#include "io/npz.h"

namespace gh::view {
struct ViewScene::Impl {
    io::GaussianCloud cloud;
    anim::PlyOrigin origin;
    std::vector<float> part_dc;  // N×3 SH DC of the part colours (empty without `part`)

    // Body: the model, the pose the PLY was made in, the rig (shape of that pose), the skinner (--motion /
    // --pose only).
    std::optional<body::BodyModel> model;
    body::BodyPose source;
    std::unique_ptr<anim::BodyRig> rig;
    std::unique_ptr<anim::GaussianSkinner> skinner;
    std::string mesh_note;

    // Animation: seq.npz frames, or a clip skinned per frame.
    int64_t frames = 1;
    double fps = 30;
    std::vector<float> seq_means, seq_rot;  // T×N×3, T×N×4
    std::vector<body::BodyPose> poses;      // per frame (clip, or seq.npz poses/trans): the mesh's pose
    int64_t frame = -1;

    // The current frame.
    std::vector<float> means, quats, sh;
    anim::SkinnedGaussians skinned;
    anim::RigFrame rig_frame;
    std::vector<float> mesh_vertices;
    std::vector<uint32_t> mesh_faces;

    // Loads the body model and the source pose like animate (RunAnimate); throws on failure.
    void LoadBody(const SceneOptions& o) {
        std::string body_path = o.body_path;
        if (body_path.empty() && !origin.body.empty()) body_path = anim::FindBeside(origin.body, o.input);
        body_path = body::ResolveBodyModelPath(body_path);
        model.emplace(body::LoadBodyModel(body_path));
        cli::Verbose("body model " + body_path + ": " + std::to_string(model->num_vertices()) + " vertices");
        source = anim::SourcePose(origin, o.input, "", 0);
        rig = std::make_unique<anim::BodyRig>(*model, source.betas);
        mesh_faces.resize(static_cast<size_t>(model->num_faces()) * 3);
        for (int f = 0; f < model->num_faces(); ++f) {
            for (int k = 0; k < 3; ++k) mesh_faces[3 * f + k] = static_cast<uint32_t>(model->faces(f, k));
        }
    }

    void MeshFromRig(const anim::RigFrame& fr) {
        const size_t v = fr.vertices.size() / 3;
        mesh_vertices.resize(3 * v);
        for (size_t i = 0; i < v; ++i) {
            for (int k = 0; k < 3; ++k) {
                mesh_vertices[3 * i + k] = static_cast<float>(fr.vertices[3 * i + k] - origin.center[k]);
            }
        }
    }

    void LoadSeq(const std::string& path) {
        const io::Npz seq = io::ReadNpz(path);
        const int64_t n = cloud.size();
        seq.RequireShape("means", {-1, n, 3},
                         "(T," + std::to_string(n) + ",3) for " + std::to_string(n) + " Gaussians");
        frames = seq.Get("means").shape[0];
        if (frames < 1) throw InputError(path, "key 'means'", "has no frames");
        seq.RequireShape("rotations", {frames, n, 4},
                         "(" + std::to_string(frames) + "," + std::to_string(n) + ",4) as 'means'");
        seq_means = seq.GetFloats("means");
        seq_rot = seq.GetFloats("rotations");
        if (seq.Has("fps")) {
            const std::vector<double> f = seq.GetDoubles("fps");
            if (f.size() != 1 || !(f[0] > 0 && f[0] <= 1000)) {
                throw InputError(path, "key 'fps'", "is not one number in (0, 1000]");
            }
            fps = f[0];
        }
        if (seq.Has("poses")) {
            try {
                poses = body::PosesFromNpz(seq);
            } catch (const Error& e) {
                poses.clear();
                cli::Warn(std::string("no body mesh for the animation: ") + e.what());
            }
            if (!poses.empty() && static_cast<int64_t>(poses.size()) != frames) poses.clear();
        }
    }
};

ViewScene::ViewScene(const SceneOptions& o) : impl_(std::make_unique<Impl>()) {
    Impl& s = *impl_;
    s.cloud = io::ReadGaussianPly(o.input);
    if (s.cloud.size() == 0) throw InputError(o.input, "element 'vertex'", "has no Gaussians");
    s.origin = anim::ParsePlyOrigin(s.cloud.comments, o.input);
    const int64_t n = s.cloud.size();
    cli::Verbose(o.input + ": " + std::to_string(n) + " Gaussians, SH degree " +
                 std::to_string(s.cloud.sh_degree));

    std::vector<uint8_t> part = s.cloud.binding.part;
    if (part.empty() && s.cloud.extras.Has("part")) part = s.cloud.extras.Column<uint8_t>("part", o.input);
    if (!part.empty()) {
        s.part_dc.resize(3 * n);
        for (int64_t i = 0; i < n; ++i) {
            const Eigen::Vector3d c = body::PartColor(part[i]);
            for (int k = 0; k < 3; ++k) s.part_dc[3 * i + k] = static_cast<float>((c[k] - 0.5) / io::kShC0);
        }
    }

    const bool skinning = !o.motion_path.empty() || !o.pose_path.empty();
    if (skinning) {
        s.LoadBody(o);  // required: errors are the tool's
        s.skinner =
            std::make_unique<anim::GaussianSkinner>(*s.rig, s.cloud, s.source, s.origin.center,
                                                    anim::SkinningMode::kAuto, /*rotate_sh=*/true, o.input);
        anim::Clip clip =
            o.motion_path.empty()
                ? anim::LoadPoseClip(o.pose_path, o.fps, o.seconds, anim::RelaxedPose(), o.max_frames)
                : anim::LoadAmassClip(o.motion_path, o.fps, o.max_frames, &*s.model);
        const std::string motion_file = o.motion_path.empty() ? o.pose_path : o.motion_path;
        if (clip.poses.empty()) throw InputError(motion_file, "key 'poses'", "gives no frames");
        for (body::BodyPose& p : clip.poses) p.trans += s.source.trans;  // as animate: start where it stands
        s.poses = std::move(clip.poses);
        s.frames = static_cast<int64_t>(s.poses.size());
        s.fps = clip.fps;
    } else {
        if (!o.seq_path.empty()) s.LoadSeq(o.seq_path);
        if (o.want_mesh) {
            try {
                s.LoadBody(o);
            } catch (const Error& e) {
                s.model.reset();
                s.rig.reset();
                s.mesh_faces.clear();
                s.mesh_note = e.what();
                cli::Verbose(std::string("no body mesh: ") + e.what());
            }
            if (s.rig && !o.seq_path.empty() && s.poses.empty()) {
                s.rig.reset();
                s.mesh_faces.clear();
                s.mesh_note = o.seq_path + " has no per-frame 'poses' and 'trans' to pose the body mesh";
            }
        } else {
            s.mesh_note = "the body mesh was not loaded";
        }
    }
    if (o.max_frames > 0 && s.frames > o.max_frames && !skinning) s.frames = o.max_frames;
    SetFrame(0);
}

ViewScene::~ViewScene() = default;

int64_t ViewScene::num_gaussians() const { return impl_->cloud.size(); }
int64_t ViewScene::num_frames() const { return impl_->frames; }
double ViewScene::fps() const { return impl_->fps; }
bool ViewScene::has_parts() const { return !impl_->part_dc.empty(); }
bool ViewScene::has_mesh() const { return impl_->rig != nullptr; }
const std::string& ViewScene::mesh_note() const { return impl_->mesh_note; }
int64_t ViewScene::frame() const { return impl_->frame; }
const std::vector<float>& ViewScene::mesh_vertices() const { return impl_->mesh_vertices; }
const std::vector<uint32_t>& ViewScene::mesh_faces() const { return impl_->mesh_faces; }

void ViewScene::SetFrame(int64_t t) {
    Impl& s = *impl_;
    t = std::clamp<int64_t>(t, 0, s.frames - 1);
    if (t == s.frame) return;
    s.frame = t;
    const size_t n = static_cast<size_t>(s.cloud.size());
    if (s.skinner) {
        s.skinner->Skin(s.poses[t], &s.skinned);
        s.MeshFromRig(s.skinned.frame);
        return;
    }
    if (!s.seq_means.empty()) {
        s.means.assign(s.seq_means.begin() + 3 * n * t, s.seq_means.begin() + 3 * n * (t + 1));
        s.quats.assign(s.seq_rot.begin() + 4 * n * t, s.seq_rot.begin() + 4 * n * (t + 1));
    }
    if (s.rig) {
        s.rig->Pose(s.poses.empty() ? s.source : s.poses[t], &s.rig_frame);
        s.MeshFromRig(s.rig_frame);
    }
}

splat::GaussianView ViewScene::Gaussians(bool part_colours) const {
    const Impl& s = *impl_;
    splat::GaussianView v = splat::ViewOf(s.cloud);
    if (s.skinner) {
        v.means = s.skinned.means.data();
        v.quats = s.skinned.quats.data();
        if (!s.skinned.sh.empty()) v.sh = s.skinned.sh.data();
    } else if (!s.means.empty()) {
        v.means = s.means.data();
        v.quats = s.quats.data();
    }
    if (part_colours && !s.part_dc.empty()) {
        v.sh = s.part_dc.data();
        v.sh_degree = 0;
    }
    return v;
}

Eigen::Vector3d ViewScene::BoxCentre() const {
    const splat::GaussianView v = Gaussians(false);
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
    for (int64_t i = 0; i < v.count; ++i) {
        for (int k = 0; k < 3; ++k) {
            lo[k] = std::min(lo[k], static_cast<double>(v.means[3 * i + k]));
            hi[k] = std::max(hi[k], static_cast<double>(v.means[3 * i + k]));
        }
    }
    return 0.5 * (lo + hi);
}

}  // namespace gh::view
