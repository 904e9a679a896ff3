// animate — skin a Gaussian PLY with a motion (AMASS motion.npz or pose.npz) and render frames / an MP4.
#include <map>
#include <vector>

#include "anim/animate.h"
#include "cli/tool.h"

int main(int argc, char** argv) {
    gh::cli::Tool tool(
        "animate",
        "Animate a 3D Gaussian human: every Gaussian follows its body binding (smpl2gs / sdsrefine PLYs) "
        "or,\n"
        "without one, its nearest canonical body vertex (LBS); rotations and SH turn with the body. Motion:\n"
        "an AMASS-style motion.npz (SMPL (T,72) / SMPL-H (T,156); Z-up, rotated -90 deg about X on read;\n"
        "resampled from mocap_framerate to --fps) or a pose.npz (one pose: eased in from the relaxed pose\n"
        "and back; several: keyframes, slerp per joint). Writes DIR/NNNN.png (and NNNN_depth.exr with\n"
        "--depth), DIR/cameras.json, optionally an MP4 and a seq.npz of per-frame means and rotations.",
        /*stochastic=*/false);
    CLI::App& app = tool.app();
    gh::anim::AnimateOptions o;
    int size = 0;
    std::vector<double> look_at, bg;
    std::string skinning = "auto";
    bool no_sh_rotation = false, no_png = false;
    const std::map<std::string, gh::anim::SkinningMode> modes = {
        {"auto", gh::anim::SkinningMode::kAuto}, {"vertex", gh::anim::SkinningMode::kNearestVertex}};

    app.add_option("input", o.input, "Gaussian PLY")->required()->type_name("IN.ply");
    app.add_option("-o,--output", o.output_dir, "Frames folder (published all at once)")->required();
    auto* motion = app.add_option("--motion", o.motion_path, "AMASS-style motion.npz")->type_name("M.npz");
    auto* pose =
        app.add_option("--pose", o.pose_path, "pose.npz (one pose, or keyframes)")->type_name("P.npz");
    motion->excludes(pose);
    app.add_option("--index", o.pose_index,
                   "--pose: only this pose of the file, eased in and back out (-1: every pose as a keyframe)")
        ->capture_default_str();
    app.add_option("--body", o.body_path,
                   "Body model .npz (default: the PLY's `body` comment, else the default model)");
    app.add_option("--source-pose", o.source_pose,
                   "The pose.npz the PLY was made in (default: the PLY's `pose` comment; none: rest)");
    app.add_option("--source-index", o.source_index, "Which pose of --source-pose")->capture_default_str();
    app.add_option("--fps", o.fps, "Output frame rate")->capture_default_str();
    app.add_option("--max-frames", o.max_frames, "At most this many frames (0: all)")->capture_default_str();
    app.add_option("--seconds", o.seconds, "pose.npz: seconds per transition")->capture_default_str();
    app.add_option("--skinning", skinning,
                   "auto (binding, else nearest vertex) or vertex (nearest vertex always)")
        ->check(CLI::IsMember(modes))
        ->capture_default_str();
    app.add_flag("--no-sh-rotation", no_sh_rotation, "Leave SH coefficients of degree >= 1 unrotated");
    app.add_option("--size", size, "Square image size in pixels")->check(CLI::Range(1, 16384));
    app.add_option("--azimuth", o.azimuth,
                   "Camera azimuth in degrees (0: in front, positive toward the body's left)")
        ->capture_default_str();
    app.add_option("--elevation", o.elevation, "Camera elevation in degrees")->capture_default_str();
    app.add_option("--radius", o.radius, "Camera distance to the look-at point")->capture_default_str();
    app.add_option("--fov", o.fov, "Vertical field of view in degrees")->capture_default_str();
    app.add_option("--orbit", o.orbit_degrees, "Degrees the camera orbits over the clip (0: fixed)")
        ->capture_default_str();
    app.add_flag("--follow", o.follow, "Look at each frame's body centre (default: the first frame's)");
    app.add_option("--look-at", look_at, "Fixed look-at point")
        ->delimiter(',')
        ->expected(3)
        ->type_name("X,Y,Z");
    app.add_option("--cameras", o.cameras_path, "cameras.json: one camera, or one per frame");
    app.add_option("--bg", bg, "Background colour in [0,1]")->delimiter(',')->expected(3)->type_name("R,G,B");
    app.add_flag("--depth", o.write_depth, "Also write NNNN_depth.exr (Z = expected depth, D)");
    app.add_flag("--no-png", no_png, "Skip the PNG frames");
    app.add_option("--video", o.video, "Also write the frames as an MP4")->type_name("F.mp4");
    std::vector<double> obj_rot, obj_off;
    bool no_optimise = false;
    app.add_option("--object", o.object_path, "A held object: any 3DGS PLY (AvatarGO composition)")
        ->type_name("O.ply");
    app.add_option("--parts", o.parts_path, "parts.npz whose contact_part names the holding region")
        ->type_name("parts.npz");
    app.add_option("--contact", o.compose.contact,
                   "The holding region: right_hand, left_hand, both_hands, a foot, face or a part");
    app.add_option(
           "--contact-mask", o.contact_mask,
           "Mask image of the frontal view (gsrender --orbit 1 with this run's --elevation/--radius/--fov)")
        ->type_name("mask.png");
    app.add_option("--mask-threshold", o.mask_threshold, "Keep Gaussians with weight >= this x the largest")
        ->capture_default_str();
    app.add_option("--object-size", o.compose.size,
                   "The object's largest extent in metres (default: 1.5 x the contact region's)");
    app.add_option("--object-rotation", obj_rot, "Object rotation, Euler degrees (R = Rz Ry Rx)")
        ->delimiter(',')
        ->expected(3)
        ->type_name("RX,RY,RZ");
    app.add_option("--object-offset", obj_off,
                   "Added to the placement (the contact region's centroid), metres")
        ->delimiter(',')
        ->expected(3)
        ->type_name("X,Y,Z");
    app.add_flag("--object-world-frame", o.compose.world_frame,
                 "--object-rotation/--object-offset in world axes (default: the contact region's frame at "
                 "the rest T-pose, carried to the PLY's pose)");
    app.add_option("--penetration-weight", o.compose.w_pen, "Weight of the non-penetration term")
        ->capture_default_str();
    app.add_option("--correspondence-weight", o.compose.w_ca, "Weight of the correspondence term")
        ->capture_default_str();
    app.add_option("--smooth-weight", o.compose.w_smooth, "Weight of the temporal smoothness term")
        ->capture_default_str();
    app.add_option("--object-samples", o.compose.samples, "Object Gaussians in the optimisation")
        ->capture_default_str();
    app.add_flag("--no-optimise", no_optimise,
                 "Render the plain Eq. 14 object motion (penetration.json still reports both)");
    app.add_option("--export-npz", o.export_npz, "Write per-frame means and rotations (seq.npz)")
        ->type_name("F");

    return tool.Run(argc, argv, [&] {
        if (size > 0) o.width = o.height = size;
        if (!look_at.empty()) {
            o.has_look_at = true;
            o.look_at = Eigen::Vector3d(look_at[0], look_at[1], look_at[2]);
        }
        if (!bg.empty()) o.background = Eigen::Vector3d(bg[0], bg[1], bg[2]);
        o.skinning = modes.at(skinning);
        o.rotate_sh = !no_sh_rotation;
        o.write_png = !no_png;
        if (!obj_rot.empty()) o.compose.rotation_deg = Eigen::Vector3d(obj_rot[0], obj_rot[1], obj_rot[2]);
        if (!obj_off.empty()) o.compose.offset = Eigen::Vector3d(obj_off[0], obj_off[1], obj_off[2]);
        o.compose.optimise = !no_optimise;
        gh::anim::RunAnimate(o);
    });
}
