// gsrender — render a 3D Gaussian PLY to PNG / EXR images (and an MP4) from orbit cameras or a cameras.json.
#include <map>
#include <vector>

#include "cli/tool.h"
#include "io/error.h"
#include "splat/gsrender.h"

int main(int argc, char** argv) {
    gh::cli::Tool tool(
        "gsrender",
        "Render an INRIA 3DGS PLY with the CPU rasteriser from orbit cameras around the Gaussians\n"
        "(azimuth 0 in front of the body on +Z, positive azimuth toward its left, +X; Y up) or from\n"
        "a cameras.json. Writes DIR/NNNN.png, NNNN_alpha.png, NNNN.exr (float RGB), NNNN_depth.exr\n"
        "(Z = expected depth) and DIR/cameras.json with the cameras used.",
        /*stochastic=*/false);
    CLI::App& app = tool.app();
    gh::splat::GsrenderOptions o;
    int size = 0;
    std::vector<double> look_at, bg;
    bool no_png = false, no_exr = false;
    std::string transfer = "none";
    const std::map<std::string, gh::io::Transfer> transfers = {{"none", gh::io::Transfer::kLinear},
                                                               {"srgb", gh::io::Transfer::kSrgb}};

    app.add_option("input", o.input, "Gaussian PLY, or - for stdin")->required()->type_name("IN.ply|-");
    app.add_option("-o,--output", o.output_dir, "Output folder (created if missing)")->required();
    auto* cams =
        app.add_option("--cameras", o.cameras_path, "cameras.json to render (replaces the orbit options)");
    std::vector<CLI::Option*> orbit = {
        app.add_option("--orbit", o.orbit, "Orbit views, azimuths evenly over 360 degrees from 0")
            ->capture_default_str(),
        app.add_option("--elevation", o.elevation, "Orbit elevation in degrees (positive above)")
            ->capture_default_str(),
        app.add_option("--radius", o.radius, "Orbit radius (distance to the look-at point)")
            ->capture_default_str(),
        app.add_option("--fov", o.fov, "Vertical field of view in degrees")->capture_default_str(),
        app.add_option("--look-at", look_at, "Orbit centre (default: centre of the Gaussians' bounding box)")
            ->delimiter(',')
            ->expected(3)
            ->type_name("X,Y,Z"),
        app.add_option("--size", size, "Square image size in pixels (sets --width and --height)")
            ->check(CLI::Range(1, 16384)),
        app.add_option("--width", o.width, "Image width in pixels")->capture_default_str(),
        app.add_option("--height", o.height, "Image height in pixels")->capture_default_str(),
    };
    for (CLI::Option* opt : orbit) opt->excludes(cams);
    orbit[5]->excludes(orbit[6])->excludes(orbit[7]);
    app.add_option("--bg", bg, "Background colour in [0,1] (default 0,0,0 black, as INRIA)")
        ->delimiter(',')
        ->expected(3)
        ->type_name("R,G,B");
    app.add_option("--video", o.video, "Also write the views in order as an MP4 (turntable)")
        ->type_name("F.mp4");
    app.add_option("--fps", o.fps, "MP4 frame rate")->capture_default_str();
    app.add_flag("--antialiased", o.antialiased, "Mip-Splatting opacity compensation");
    app.add_option("--sh-degree", o.sh_degree, "Evaluate SH up to this degree (-1: the file's)")
        ->capture_default_str();
    app.add_option("--color-transfer", transfer,
                   "PNG/MP4 encoding: none (values as rendered; 3DGS colours are display-encoded) or srgb "
                   "(treat them as linear light and apply the sRGB curve)")
        ->check(CLI::IsMember(transfers))
        ->capture_default_str();
    app.add_flag("--no-png", no_png, "Skip NNNN.png and NNNN_alpha.png");
    app.add_flag("--no-exr", no_exr, "Skip NNNN.exr and NNNN_depth.exr");

    return tool.Run(argc, argv, [&] {
        if (size > 0) o.width = o.height = size;
        if (!look_at.empty()) {
            o.has_look_at = true;
            o.look_at = Eigen::Vector3d(look_at[0], look_at[1], look_at[2]);
        }
        if (!bg.empty()) o.background = Eigen::Vector3d(bg[0], bg[1], bg[2]);
        o.transfer = transfers.at(transfer);
        o.write_png = !no_png;
        o.write_exr = !no_exr;
        gh::splat::RunGsrender(o);
    });
}
