// gsview — look at a 3D Gaussian PLY (optionally animated) in a window, or render the view headless (OSMesa).
#include <vector>

#include "cli/tool.h"
#include "view/gsview.h"

int main(int argc, char** argv) {
    gh::cli::Tool tool(
        "gsview",
        "Interactive viewer for an INRIA 3DGS PLY: the CPU rasteriser's image (as gsrender renders it) "
        "drawn\n"
        "with OpenGL in a GLFW window, or offscreen through OSMesa with --headless. Animation: a seq.npz\n"
        "(animate --export-npz), or an AMASS motion.npz (Z-up, rotated -90 deg about X on read) / pose.npz\n"
        "skinned as animate does. Keys: left drag orbit, right/middle drag pan, scroll zoom, space\n"
        "play/pause, M body mesh, P part colours, arrows step, R reset, Q/Esc quit. FPS in the title.",
        /*stochastic=*/false);
    CLI::App& app = tool.app();
    gh::view::GsviewOptions o;
    gh::view::SceneOptions& s = o.scene;
    int size = 0;
    std::vector<double> look_at, bg;

    app.add_option("input", s.input, "Gaussian PLY")->required()->type_name("IN.ply");
    auto* seq =
        app.add_option("--seq", s.seq_path, "seq.npz: per-frame means, rotations (animate --export-npz)")
            ->type_name("seq.npz");
    auto* motion = app.add_option("--motion", s.motion_path, "AMASS-style motion.npz")->type_name("M.npz");
    auto* pose =
        app.add_option("--pose", s.pose_path, "pose.npz (one pose, or keyframes)")->type_name("P.npz");
    seq->excludes(motion)->excludes(pose);
    motion->excludes(pose);
    app.add_option("--body", s.body_path,
                   "Body model .npz (default: the PLY's `body` comment, else the default)");
    app.add_option("--fps", s.fps, "--motion / --pose frame rate")->capture_default_str();
    app.add_option("--seconds", s.seconds, "--pose: seconds per transition")->capture_default_str();
    app.add_option("--max-frames", s.max_frames, "At most this many animation frames (0: all)")
        ->capture_default_str();
    app.add_option("--frame", o.frame, "Animation frame shown first (--headless: the one rendered)")
        ->capture_default_str();
    app.add_flag("--headless", o.headless, "No window: render through OSMesa into -o");
    app.add_option("-o,--output", o.output, "--headless: the PNG to write")->type_name("view.png");
    app.add_option("--size", size, "Square window / image size in pixels (default 1024)")
        ->check(CLI::Range(1, 16384));
    app.add_option("--width", o.width, "Window / image width")->capture_default_str();
    app.add_option("--height", o.height, "Window / image height")->capture_default_str();
    app.add_option("--azimuth", o.azimuth,
                   "Camera azimuth in degrees (0: in front, positive toward the body's left)")
        ->capture_default_str();
    app.add_option("--elevation", o.elevation, "Camera elevation in degrees (positive above)")
        ->capture_default_str();
    app.add_option("--radius", o.radius, "Camera distance to the look-at point")->capture_default_str();
    app.add_option("--fov", o.fov, "Vertical field of view in degrees")->capture_default_str();
    app.add_option("--look-at", look_at, "Orbit centre (default: the Gaussians' bounding-box centre)")
        ->delimiter(',')
        ->expected(3)
        ->type_name("X,Y,Z");
    app.add_option("--bg", bg, "Background colour in [0,1] (default 0,0,0)")
        ->delimiter(',')
        ->expected(3)
        ->type_name("R,G,B");
    app.add_flag("--mesh", o.show_mesh, "Start with the body mesh overlay (key M)");
    app.add_flag("--parts", o.part_colours, "Start in part colours (key P)");
    app.add_flag("--paused", o.paused, "Start with the animation paused (key space)");
    app.add_option("--benchmark", o.benchmark,
                   "Draw N frames of a camera turning 360 degrees (window, or OSMesa with --headless), "
                   "print the FPS on stdout and exit")
        ->type_name("N");
    app.add_option("--screenshot", o.screenshot,
                   "Window: write what it shows after --exit-after frames (default 2)")
        ->type_name("F.png");
    app.add_option("--exit-after", o.exit_after, "Window: close after N frames (0: when you close it)")
        ->type_name("N");

    return tool.Run(argc, argv, [&] {
        if (size > 0) o.width = o.height = size;
        if (!look_at.empty()) {
            o.has_look_at = true;
            o.look_at = Eigen::Vector3d(look_at[0], look_at[1], look_at[2]);
        }
        if (!bg.empty()) o.background = Eigen::Vector3d(bg[0], bg[1], bg[2]);
        gh::view::RunGsview(o);
    });
}
