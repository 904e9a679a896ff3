// mesh2gs — any triangle mesh (OBJ, PLY, OFF, STL) → area-uniform surface Gaussians (INRIA 3DGS PLY).
#include <vector>

#include "body/mesh2gs.h"
#include "cli/tool.h"

int main(int argc, char** argv) {
    gh::cli::Tool tool(
        "mesh2gs",
        "Sample 3D Gaussians uniformly over a mesh's surface, coloured from the mesh, as an INRIA 3DGS PLY\n"
        "(e.g. a held object for `animate --object`). Colours: per-vertex colours interpolated at each\n"
        "sample, else per-face colours, else --color. Units are kept (metres expected; see --scale).",
        /*stochastic=*/true);
    CLI::App& app = tool.app();
    gh::body::Mesh2gsOptions o;
    auto& g = o.gaussians;
    bool no_center = false;
    std::vector<double> color = {g.color.x(), g.color.y(), g.color.z()};
    app.add_option("mesh", o.mesh_path, "Input mesh: .obj, .ply, .off or .stl")
        ->type_name("MESH")
        ->required();
    app.add_option("-o,--output", o.output, "Output PLY, or - for stdout")->capture_default_str();
    app.add_option("--count", g.count,
                   "Gaussians (0: 50,000 per square metre of surface, clamped to [1000, 20000])")
        ->capture_default_str();
    app.add_option("--opacity", g.opacity, "Initial opacity in (0,1)")->capture_default_str();
    app.add_option("--flatness", g.flatness, "Scale along the surface normal relative to the in-plane scale")
        ->capture_default_str();
    app.add_option("--sh-degree", g.sh_degree, "Spherical-harmonics degree 0..3 (higher bands start at zero)")
        ->capture_default_str();
    app.add_option("--color", color, "Colour in [0,1] for a mesh without vertex or face colours")
        ->delimiter(',')
        ->expected(3)
        ->type_name("R,G,B")
        ->capture_default_str();
    app.add_option("--scale", o.scale, "Multiply positions (after centring) by this, e.g. 0.001 for mm")
        ->capture_default_str();
    app.add_flag("--no-center", no_center,
                 "Keep the mesh's coordinates (default: centre on its bounding-box centre)");

    return tool.Run(argc, argv, [&] {
        o.center = !no_center;
        g.color = {color[0], color[1], color[2]};
        g.seed = tool.common().seed;
        gh::body::RunMesh2gs(o);
    });
}
