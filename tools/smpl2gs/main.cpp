// smpl2gs — posed body mesh → 3D Gaussians (INRIA 3DGS PLY with the binding extras).
#include <map>

#include "body/smpl2gs.h"
#include "cli/tool.h"

int main(int argc, char** argv) {
    gh::cli::Tool tool(
        "smpl2gs",
        "Pose the body model and emit 3D Gaussians bound to its surface, as an INRIA 3DGS PLY.\n"
        "POSE.npz holds `poses` (N,72) axis-angle in the Y-up SMPL world (or (N,156) SMPL-H: the\n"
        "body's 66 values are used), optional `betas` and `trans`; no pose file gives the rest pose.",
        /*stochastic=*/true);
    CLI::App& app = tool.app();
    gh::body::Smpl2gsOptions o;
    bool no_center = false;
    auto& g = o.gaussians;
    const std::map<std::string, gh::body::GaussianMode> modes = {
        {"vertex", gh::body::GaussianMode::kVertex}, {"surface", gh::body::GaussianMode::kSurface}};
    const std::map<std::string, gh::body::ColorScheme> colors = {{"random", gh::body::ColorScheme::kRandom},
                                                                 {"gray", gh::body::ColorScheme::kGray},
                                                                 {"skin", gh::body::ColorScheme::kSkin},
                                                                 {"parts", gh::body::ColorScheme::kParts}};

    std::string mode = "vertex", color = "random";
    app.add_option("pose", o.pose_path, "pose.npz, or - for stdin (none: the rest pose)")
        ->type_name("POSE.npz|-");
    app.add_option("-o,--output", o.output, "Output PLY, or - for stdout")->capture_default_str();
    app.add_option("--body", o.body_path,
                   "Body model .npz (SMPL, SMPL-H, SMPL-X layout; default: $GH_BODY_MODEL, else "
                   "data/body/anny_smpl.npz)");
    app.add_option("--index", o.index, "Which pose of N to use")->capture_default_str();
    app.add_option("--mode", mode,
                   "vertex: one Gaussian per vertex (seed 000); surface: area-uniform samples")
        ->check(CLI::IsMember(modes))
        ->capture_default_str();
    app.add_option("--count", g.count, "Surface samples (surface mode)")->capture_default_str();
    app.add_option("--color", color,
                   "Initial colour: random U(0,1), gray, skin, or parts (one colour per part)")
        ->check(CLI::IsMember(colors))
        ->capture_default_str();
    app.add_option("--sh-degree", g.sh_degree, "Spherical-harmonics degree 0..3 (higher bands start at zero)")
        ->capture_default_str();
    app.add_option("--opacity", g.opacity, "Initial opacity in (0,1)")->capture_default_str();
    app.add_option("--flatness", g.flatness, "Scale along the surface normal relative to the in-plane scale")
        ->capture_default_str();
    app.add_flag("--no-center", no_center, "Keep world positions (default: centre on the posed mesh's mean)");
    app.add_option("--mesh-out", o.mesh_out, "Also write the posed mesh (binary PLY with part colours)");

    return tool.Run(argc, argv, [&] {
        o.center = !no_center;
        g.mode = modes.at(mode);
        g.color = colors.at(color);
        g.seed = tool.common().seed;
        gh::body::RunSmpl2gs(o);
    });
}
