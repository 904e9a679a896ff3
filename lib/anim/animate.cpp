#include "anim/animate.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "anim/clip.h"
#include "body/pose_io.h"
#include "cli/log.h"
#include "io/error.h"
#include "io/file.h"
#include "io/gaussian_ply.h"
#include "io/npz.h"
#include "splat/camera.h"
#include "splat/rasterize.h"

namespace gh::anim {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
constexpr int kWarmUpSteps = 8;

double Ms(Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double, std::milli>(b - a).count();
}

std::string Index4(int64_t i) {
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%04lld", static_cast<long long>(i));
    return buf;
}

bool EndsWith(const std::string& s, const std::string& suffix) {
    if (s.size() < suffix.size()) return false;
    std::string tail = s.substr(s.size() - suffix.size());
    for (char& c : tail) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return tail == suffix;
}

Eigen::Vector3d BoxCentre(const std::vector<float>& means) {
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
    for (size_t i = 0; i + 2 < means.size(); i += 3) {
        const Eigen::Vector3d p(means[i], means[i + 1], means[i + 2]);
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
    }
    return means.empty() ? Eigen::Vector3d::Zero() : Eigen::Vector3d(0.5 * (lo + hi));
}

}  // namespace

std::string FindBeside(const std::string& path, const std::string& ply) {
    std::error_code ec;
    if (fs::is_regular_file(path, ec)) return path;
    const fs::path beside = fs::path(ply).parent_path() / path;
    if (fs::path(path).is_relative() && fs::is_regular_file(beside, ec)) return beside.string();
    return "";
}

body::BodyPose SourcePose(const PlyOrigin& origin, const std::string& ply, const std::string& override_path,
                          int64_t override_index, const std::string& hint) {
    std::string pose_file = override_path;
    const int64_t index = override_path.empty() ? origin.pose_index : override_index;
    if (pose_file.empty() && origin.source_pose) {
        cli::Verbose("the PLY was made in the pose its source_pose comment holds");
        return *origin.source_pose;  // the values in the header: no file needed
    }
    if (pose_file.empty() && !origin.pose_file.empty()) {
        pose_file = FindBeside(origin.pose_file, ply);
        if (pose_file.empty())
            throw InputError(ply, "comment 'pose'",
                             "names " + origin.pose_file + ", which cannot be read" + hint);
    }
    if (pose_file.empty()) return {};  // `pose rest`, or no comment
    const std::vector<body::BodyPose> poses = body::PosesFromNpz(io::ReadNpz(pose_file));
    if (index >= static_cast<int64_t>(poses.size()))
        throw InputError(pose_file, "key 'poses'",
                         "index " + std::to_string(index) + " is out of range: the file holds " +
                             std::to_string(poses.size()) + " pose(s)");
    cli::Verbose("the PLY was made in pose " + std::to_string(index) + " of " + pose_file);
    return poses[index];
}

PlyOrigin ParsePlyOrigin(const std::vector<std::string>& comments, const std::string& source) {
    PlyOrigin o;
    for (const std::string& c : comments) {
        std::istringstream in(c);
        std::string word;
        in >> word;
        if (word == "center") {
            double x, y, z;
            if (!(in >> x >> y >> z) || !std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z))
                throw InputError(source, "comment 'center'", "is not three finite numbers: '" + c + "'");
            o.center = {x, y, z};
        } else if (word == "body") {
            o.body = c.substr(5);
        } else if (word == "pose") {
            const std::string rest = c.substr(5);
            if (rest == "rest") continue;
            const size_t at = rest.rfind(" index ");
            if (at == std::string::npos) {
                o.pose_file = rest;
                continue;
            }
            o.pose_file = rest.substr(0, at);
            try {
                o.pose_index = std::stoll(rest.substr(at + 7));
            } catch (const std::exception&) {
                throw InputError(source, "comment 'pose'", "has a bad index: '" + c + "'");
            }
        }
    }
    o.source_pose = body::ParseSourcePoseComment(comments, source);
    return o;
}

void AnimateOptions::Check() const {
    if (input.empty()) throw UsageError("an input PLY is required");
    if (output_dir.empty() || output_dir == "-") throw UsageError("-o must name an output folder");
    if (motion_path.empty() == pose_path.empty()) throw UsageError("give exactly one of --motion and --pose");
    if (!(fps > 0 && fps <= 1000)) throw UsageError("--fps must lie in (0, 1000]");
    if (max_frames < 0) throw UsageError("--max-frames must be >= 0");
    if (!(seconds > 0 && seconds <= 3600)) throw UsageError("--seconds must lie in (0, 3600]");
    if (source_index < 0) throw UsageError("--source-index must be >= 0");
    if (pose_index < -1) throw UsageError("--index must be >= 0 (or -1: every pose as a keyframe)");
    if (pose_index >= 0 && pose_path.empty()) throw UsageError("--index needs --pose");
    if (width < 1 || width > 16384 || height < 1 || height > 16384)
        throw UsageError("--size must be in [1, 16384]");
    if (!(elevation >= -90 && elevation <= 90)) throw UsageError("--elevation must lie in [-90, 90] degrees");
    if (!(radius > 0) || !std::isfinite(radius)) throw UsageError("--radius must be a positive number");
    if (!(fov > 0 && fov < 180)) throw UsageError("--fov must lie in (0, 180) degrees");
    if (!std::isfinite(azimuth) || !std::isfinite(orbit_degrees))
        throw UsageError("--azimuth and --orbit must be finite");
    if (has_look_at && !look_at.allFinite()) throw UsageError("--look-at must be three finite numbers");
    for (int k = 0; k < 3; ++k) {
        if (!(background[k] >= 0 && background[k] <= 1))
            throw UsageError("--bg must be three numbers in [0, 1]");
    }
    if (!video.empty() && (video == "-" || !EndsWith(video, ".mp4")))
        throw UsageError("--video must name a .mp4 file");
    if (!export_npz.empty() && export_npz == "-") throw UsageError("--export-npz cannot be stdout");
    const int regions = !parts_path.empty() + !compose.contact.empty() + !contact_mask.empty();
    if (!object_path.empty() && regions == 0)
        throw UsageError(
            "--object needs the contact region: --parts parts.npz, --contact PART or --contact-mask");
    if (object_path.empty() && regions > 0)
        throw UsageError("--parts, --contact and --contact-mask place an --object; give one");
    if (regions > 1) throw UsageError("give one of --parts, --contact and --contact-mask");
    if (!(mask_threshold > 0 && mask_threshold <= 1)) throw UsageError("--mask-threshold must lie in (0, 1]");
    if (!(compose.size >= 0) || !std::isfinite(compose.size)) throw UsageError("--object-size must be >= 0");
    if (compose.samples < 1 || compose.samples > 100000)
        throw UsageError("--object-samples must be in [1, 100000]");
    for (double w : {compose.w_ca, compose.w_pen, compose.w_smooth}) {
        if (!(w >= 0) || !std::isfinite(w)) throw UsageError("the object's term weights must be >= 0");
    }
    if (!compose.rotation_deg.allFinite() || !compose.offset.allFinite())
        throw UsageError("--object-rotation and --object-offset must be finite");
}

AnimateResult RunAnimate(const AnimateOptions& o) {
    o.Check();
    AnimateResult result;

    // Every input is read and checked before any output exists.
    io::GaussianCloud cloud = io::ReadGaussianPly(o.input);
    if (cloud.size() == 0) throw InputError(o.input, "element 'vertex'", "has no Gaussians");
    const PlyOrigin origin = ParsePlyOrigin(cloud.comments, o.input);
    const bool bound = !cloud.binding.empty() && o.skinning == SkinningMode::kAuto;

    std::string body_path = o.body_path;
    if (body_path.empty() && !origin.body.empty()) body_path = FindBeside(origin.body, o.input);
    try {
        body_path = body::ResolveBodyModelPath(body_path);
    } catch (const Error& e) {
        if (!bound && o.body_path.empty()) {
            throw InputError(
                o.input, "property 'bind_face'",
                std::string("is missing (no binding) and no body model was found for nearest-vertex "
                            "skinning: ") +
                    e.what());
        }
        throw;
    }
    const body::BodyModel model = body::LoadBodyModel(body_path);
    cli::Verbose("body model " + body_path + ": " + std::to_string(model.num_vertices()) + " vertices");

    const body::BodyPose source = SourcePose(origin, o.input, o.source_pose, o.source_index,
                                             ": pass the pose it was made in with --source-pose");
    const BodyRig rig(model, source.betas);
    const GaussianSkinner skinner(rig, cloud, source, origin.center, o.skinning, o.rotate_sh, o.input);
    result.gaussians = skinner.size();
    result.bound = skinner.num_bound();
    result.nearest = skinner.num_nearest();
    cli::Verbose(std::to_string(result.bound) + " Gaussians follow their binding, " +
                 std::to_string(result.nearest) + " their nearest body vertex");

    // The held object: its contact region, then its placement against the human at the source pose.
    std::unique_ptr<HeldObject> held;
    std::string contact_name;
    if (!o.object_path.empty()) {
        std::vector<uint8_t> mask;
        std::vector<double> weights;
        ComposeOptions co = o.compose;
        co.optimise = true;  // both motions are measured; --no-optimise only renders the plain one
        if (!o.parts_path.empty()) {
            const io::Npz parts = io::ReadNpz(o.parts_path);
            std::string c;
            if (parts.Has("contact_part")) {
                const std::vector<std::string> v = parts.Get("contact_part").Strings();
                if (!v.empty()) c = v[0];
            }
            if (c.empty())
                throw InputError(o.parts_path, "key 'contact_part'",
                                 "is missing or empty: the text names no held object (pass --contact PART)");
            if (!ContactRegion(model, c, &mask))
                throw InputError(o.parts_path, "key 'contact_part'", "'" + c + "' is not a body region");
            co.contact = c;
        } else if (!o.contact_mask.empty()) {
            // Eq. 11: the mask of a frontal render (gsrender's orbit camera at azimuth 0 with this run's
            // elevation, radius and fov, looking at the PLY's bounding-box centre), back-projected.
            const io::RgbImage img = io::ReadRgbImage(o.contact_mask);
            const splat::Camera front = splat::OrbitCamera(0, o.elevation, o.radius, BoxCentre(cloud.means),
                                                           o.fov, img.width, img.height);
            std::vector<float> m(static_cast<size_t>(img.width) * img.height);
            for (size_t u = 0; u < m.size(); ++u)
                m[u] = (img.rgb[3 * u] + img.rgb[3 * u + 1] + img.rgb[3 * u + 2]) / 3.f;
            weights = MaskWeights(cloud, front, m);
            const double top = *std::max_element(weights.begin(), weights.end());
            if (!(top > 0))
                throw InputError(o.contact_mask, "",
                                 "covers no Gaussian of " + o.input + " in the frontal view");
            mask.assign(model.num_vertices(), 0);
            int64_t kept = 0;
            for (size_t i = 0; i < weights.size(); ++i) {
                if (weights[i] < o.mask_threshold * top) {
                    weights[i] = 0;
                    continue;
                }
                mask[skinner.anchor_vertex()[i]] = 1;
                ++kept;
            }
            co.contact = "mask " + o.contact_mask;
            cli::Verbose(o.contact_mask + ": " + std::to_string(kept) + " human Gaussians on the mask");
        } else if (!ContactRegion(model, co.contact, &mask)) {
            throw UsageError(
                "--contact '" + co.contact +
                "' is not a body region (left_hand, right_hand, both_hands, left_foot, right_foot, face "
                "or a part: head, left_arm, right_arm, torso, left_leg, right_leg)");
        }
        contact_name = co.contact;
        const io::GaussianCloud object = io::ReadGaussianPly(o.object_path);
        RigFrame src;
        rig.Pose(source, &src);
        held = std::make_unique<HeldObject>(object, o.object_path, rig, src, origin.center, cloud.means,
                                            skinner.anchor_vertex(), mask, co, weights);
        cli::Verbose(std::to_string(held->size()) + " object Gaussians held by the " + contact_name);
    }

    Clip clip = o.motion_path.empty() ? LoadPoseClip(o.pose_path, o.fps, o.seconds,
                                                     RelaxedPose(o.actions_path), o.max_frames, o.pose_index)
                                      : LoadAmassClip(o.motion_path, o.fps, o.max_frames, &model);
    const std::string motion_file = o.motion_path.empty() ? o.pose_path : o.motion_path;
    if (clip.poses.empty()) throw InputError(motion_file, "key 'poses'", "gives no frames");
    for (body::BodyPose& p : clip.poses) p.trans += source.trans;  // start where the PLY's body stands
    const int64_t T = static_cast<int64_t>(clip.poses.size());
    result.frames = T;
    if (held) {
        // The object's correction is solved frame after frame, each from the previous one: warm it up along
        // a path from the pose the object was placed in to the first frame, so that a first frame far from
        // it starts from a nearby solution rather than from deep inside the body.
        RigFrame warm;
        body::BodyPose from = source;
        from.betas.clear();
        for (int k = 1; k <= kWarmUpSteps; ++k) {
            rig.Pose(InterpolatePose(from, clip.poses[0], static_cast<double>(k) / kWarmUpSteps), &warm);
            held->Step(warm);
        }
    }

    std::vector<splat::Camera> file_cameras;
    if (!o.cameras_path.empty()) {
        file_cameras = splat::ReadCamerasJson(o.cameras_path);
        if (file_cameras.size() != 1 && static_cast<int64_t>(file_cameras.size()) != T) {
            throw InputError(o.cameras_path, "cameras",
                             "holds " + std::to_string(file_cameras.size()) +
                                 " cameras; expected 1 or one per frame (" + std::to_string(T) + ")");
        }
        for (size_t i = 1; i < file_cameras.size(); ++i) {
            if (file_cameras[i].width != file_cameras[0].width ||
                file_cameras[i].height != file_cameras[0].height)
                throw InputError(o.cameras_path, "cameras[" + std::to_string(i) + "]",
                                 "has a different size from cameras[0]; frames need one size");
        }
    }

    // Outputs: an unwritable folder or a missing encoder fails before the work.
    io::StagedFolder stage(o.output_dir);
    if (!o.export_npz.empty()) io::AtomicFile(o.export_npz).CheckWritable();
    const int width = file_cameras.empty() ? o.width : file_cameras[0].width;
    const int height = file_cameras.empty() ? o.height : file_cameras[0].height;
    std::unique_ptr<io::Mp4Writer> video;
    if (!o.video.empty()) {
        io::AtomicFile(o.video).CheckWritable();
        video = std::make_unique<io::Mp4Writer>(o.video, width, height, o.fps);
    }

    // Human and object rendered together: one set of buffers, the object after the human (its SH truncated
    // or zero-padded to the human's degree).
    const int64_t M = held ? held->size() : 0;
    const int K = cloud.num_sh();
    std::vector<float> all_means, all_quats, all_scales, all_opacities, all_sh;
    if (held) {
        const io::GaussianCloud& obj = held->placed();
        const int Ko = obj.num_sh();
        all_scales = cloud.log_scales;
        all_scales.insert(all_scales.end(), obj.log_scales.begin(), obj.log_scales.end());
        all_opacities = cloud.opacities;
        all_opacities.insert(all_opacities.end(), obj.opacities.begin(), obj.opacities.end());
        all_sh = cloud.sh;
        all_sh.resize(cloud.sh.size() + static_cast<size_t>(M) * K * 3, 0.f);
        for (int64_t i = 0; i < M; ++i)
            for (int k = 0; k < std::min(K, Ko); ++k)
                for (int c = 0; c < 3; ++c)
                    all_sh[cloud.sh.size() + (i * K + k) * 3 + c] = obj.sh[(i * Ko + k) * 3 + c];
    }
    std::vector<float> obj_means(3 * static_cast<size_t>(M)), obj_quats(4 * static_cast<size_t>(M));
    nlohmann::json pen_frames = nlohmann::json::array();
    std::vector<float> seq_obj_means, seq_obj_rot, seq_obj_transforms;

    const bool exporting = !o.export_npz.empty();
    std::vector<float> seq_means, seq_rot, seq_poses, seq_trans;
    const int64_t N = skinner.size();
    if (exporting) {
        seq_means.reserve(static_cast<size_t>(T * N * 3));
        seq_rot.reserve(static_cast<size_t>(T * N * 4));
    }

    splat::RenderOptions ropt;
    ropt.background = o.background.cast<float>();
    ropt.depth_outputs = o.write_depth;
    SkinnedGaussians skinned;
    splat::RenderOutput out;
    std::vector<splat::Camera> cameras;
    Eigen::Vector3d look_at = o.look_at;
    cli::Progress progress("animating", T, "frames");
    for (int64_t t = 0; t < T; ++t) {
        const auto t0 = Clock::now();
        skinner.Skin(clip.poses[t], &skinned);
        const auto t1 = Clock::now();
        result.skin_ms += Ms(t0, t1);
        const float* means = skinned.means.data();
        const float* quats = skinned.quats.data();
        if (held) {
            const HeldObject::FrameResult fr = held->Step(skinned.frame);
            const RigidTransform& used = o.compose.optimise ? fr.optimised : fr.plain;
            held->Apply(used, obj_means.data(), obj_quats.data(), nullptr);
            all_means.assign(skinned.means.begin(), skinned.means.end());
            all_means.insert(all_means.end(), obj_means.begin(), obj_means.end());
            all_quats.assign(skinned.quats.begin(), skinned.quats.end());
            all_quats.insert(all_quats.end(), obj_quats.begin(), obj_quats.end());
            if (!skinned.sh.empty()) std::copy(skinned.sh.begin(), skinned.sh.end(), all_sh.begin());
            means = all_means.data();
            quats = all_quats.data();
            auto stats = [](const PenetrationStats& p) {
                return nlohmann::json{{"inside_fraction", p.inside_fraction},
                                      {"max_depth", p.max_depth},
                                      {"contact_distance", p.contact_distance}};
            };
            pen_frames.push_back(
                {{"frame", t}, {"plain", stats(fr.plain_stats)}, {"optimised", stats(fr.optimised_stats)}});
            for (auto [acc, cur] :
                 {std::pair{&result.plain, &fr.plain_stats}, {&result.optimised, &fr.optimised_stats}}) {
                acc->inside_fraction += cur->inside_fraction / static_cast<double>(T);
                acc->max_depth = std::max(acc->max_depth, cur->max_depth);
                acc->contact_distance = std::max(acc->contact_distance, cur->contact_distance);
            }
            if (exporting) {
                seq_obj_means.insert(seq_obj_means.end(), obj_means.begin(), obj_means.end());
                seq_obj_rot.insert(seq_obj_rot.end(), obj_quats.begin(), obj_quats.end());
                const Eigen::Vector3d shift =
                    used.rotation * origin.center + used.translation - origin.center;
                for (int r = 0; r < 4; ++r)
                    for (int c = 0; c < 4; ++c)
                        seq_obj_transforms.push_back(static_cast<float>(
                            r == 3 ? (c == 3 ? 1.0 : 0.0) : (c == 3 ? shift[r] : used.rotation(r, c))));
            }
        }

        splat::Camera cam;
        if (!file_cameras.empty()) {
            cam = file_cameras[file_cameras.size() == 1 ? 0 : t];
        } else {
            if (!o.has_look_at && (t == 0 || o.follow)) look_at = BoxCentre(skinned.means);
            const double az = o.azimuth + o.orbit_degrees * static_cast<double>(t) / static_cast<double>(T);
            cam = splat::OrbitCamera(az, o.elevation, o.radius, look_at, o.fov, o.width, o.height);
        }
        cam.name = Index4(t);
        cameras.push_back(cam);

        splat::GaussianView view;
        view.count = N + M;
        view.sh_degree = cloud.sh_degree;
        view.means = means;
        view.quats = quats;
        view.log_scales = held ? all_scales.data() : cloud.log_scales.data();
        view.opacities = held ? all_opacities.data() : cloud.opacities.data();
        view.sh = held ? all_sh.data() : (skinned.sh.empty() ? cloud.sh.data() : skinned.sh.data());
        const auto t2 = Clock::now();
        splat::Render(view, cam, ropt, nullptr, &out);
        result.render_ms += Ms(t2, Clock::now());

        if (o.write_png)
            io::WritePng8(stage.File(cam.name + ".png"), cam.width, cam.height, 3, out.rgb.data(),
                          o.transfer);
        if (o.write_depth) {
            io::WriteExr(stage.File(cam.name + "_depth.exr"), cam.width, cam.height,
                         {{"Z", out.depth_expected.data(), 1}, {"D", out.depth.data(), 1}});
        }
        if (video) video->Add(out.rgb.data(), o.transfer);
        if (exporting) {
            seq_means.insert(seq_means.end(), skinned.means.begin(), skinned.means.end());
            seq_rot.insert(seq_rot.end(), skinned.quats.begin(), skinned.quats.end());
            for (double a : clip.poses[t].axis_angle) seq_poses.push_back(static_cast<float>(a));
            for (int c = 0; c < 3; ++c) seq_trans.push_back(static_cast<float>(clip.poses[t].trans[c]));
        }
        progress.Advance();
    }
    progress.Finish();
    splat::WriteCamerasJson(stage.File("cameras.json"), cameras);
    if (held) {
        auto stats = [](const PenetrationStats& p) {
            return nlohmann::json{{"inside_fraction", p.inside_fraction},
                                  {"max_depth", p.max_depth},
                                  {"contact_distance", p.contact_distance}};
        };
        const nlohmann::json pen = {
            {"object", o.object_path},
            {"contact", contact_name},
            {"frames_count", T},
            {"rendered", o.compose.optimise ? "optimised" : "plain"},
            {"overall", {{"plain", stats(result.plain)}, {"optimised", stats(result.optimised)}}},
            {"frames", pen_frames},
        };
        io::WriteFileAtomic(stage.File("penetration.json"), pen.dump(2) + "\n");
    }
    result.skin_ms /= T;
    result.render_ms /= T;

    if (exporting) {
        // Upstream keys first, then the per-frame ones (replacing the source clip's own poses and trans), and
        // the clip's one body shape: the source pose's betas, not a pose batch's per-sample betas and joints.
        io::Npz seq;
        for (const std::string& k : clip.upstream.keys()) {
            if (k == "poses" || k == "trans" || k == "mocap_framerate" || k == "mocap_frame_rate" ||
                k == "means" || k == "rotations" || k == "fps" || k == "betas" || k == "joints")
                continue;
            seq.Set(k, clip.upstream.Get(k));
        }
        const std::vector<float> betas(source.betas.begin(), source.betas.end());
        seq.Set("betas", io::Array::From<float>({static_cast<int64_t>(betas.size())}, betas));
        seq.Set("poses", io::Array::From<float>({T, body::kSmplPoseDim}, seq_poses));
        seq.Set("trans", io::Array::From<float>({T, 3}, seq_trans));
        seq.Set("means", io::Array::From<float>({T, N, 3}, seq_means));
        seq.Set("rotations", io::Array::From<float>({T, N, 4}, seq_rot));
        seq.Set("fps", io::Array::From<float>({}, {static_cast<float>(o.fps)}));
        if (held) {
            seq.Set("object_means", io::Array::From<float>({T, M, 3}, seq_obj_means));
            seq.Set("object_rotations", io::Array::From<float>({T, M, 4}, seq_obj_rot));
            seq.Set("object_transforms", io::Array::From<float>({T, 4, 4}, seq_obj_transforms));
        }
        io::WriteNpz(o.export_npz, seq);
    }
    try {
        if (video) video->Commit();
        stage.Publish();
    } catch (...) {
        if (!o.video.empty()) std::remove(o.video.c_str());
        if (exporting) std::remove(o.export_npz.c_str());
        throw;
    }
    char buf[256];
    std::snprintf(buf, sizeof(buf),
                  "wrote %lld frames of %lld Gaussians to %s (skinning %.2f ms, render %.1f ms per frame)",
                  static_cast<long long>(T), static_cast<long long>(N), o.output_dir.c_str(), result.skin_ms,
                  result.render_ms);
    cli::Info(buf);
    return result;
}

}  // namespace gh::anim
