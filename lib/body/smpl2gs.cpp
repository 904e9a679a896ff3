#include "body/smpl2gs.h"

#include <chrono>
#include <cstdio>

#include "body/mesh_io.h"
#include "body/pose_io.h"
#include "cli/log.h"
#include "io/error.h"
#include "io/file.h"
#include "io/npz.h"

namespace gh::body {
namespace {

// PLY comments are single lines.
std::string OneLine(std::string s) {
    for (char& c : s) {
        if (c == '\n' || c == '\r') c = ' ';
    }
    return s;
}

}  // namespace

void Smpl2gsOptions::Check() const {
    if (index < 0) throw UsageError("--index must be >= 0");
    if (gaussians.mode == GaussianMode::kSurface && (gaussians.count < 1 || gaussians.count > 50'000'000)) {
        throw UsageError("--count must be in [1, 50000000]");
    }
    if (gaussians.sh_degree < 0 || gaussians.sh_degree > 3) throw UsageError("--sh-degree must be 0..3");
    if (!(gaussians.opacity > 0 && gaussians.opacity < 1)) throw UsageError("--opacity must lie in (0, 1)");
    if (!(gaussians.flatness > 0 && gaussians.flatness <= 1))
        throw UsageError("--flatness must lie in (0, 1]");
    if (output.empty()) throw UsageError("-o must name a file or '-'");
    if (mesh_out == "-")
        throw UsageError("--mesh-out cannot be stdout; stdout carries the Gaussians with -o -");
    if (!mesh_out.empty() && mesh_out == output) throw UsageError("--mesh-out and -o name the same file");
}

Smpl2gsResult RunSmpl2gs(const Smpl2gsOptions& o) {
    o.Check();
    // Fail on an unwritable target before any work.
    io::AtomicFile out(o.output);
    out.CheckWritable();
    if (!o.mesh_out.empty()) io::AtomicFile(o.mesh_out).CheckWritable();

    const std::string body_path = ResolveBodyModelPath(o.body_path);
    BodyModel model = LoadBodyModel(body_path);
    cli::Verbose("body model " + body_path + ": " + std::to_string(model.num_vertices()) + " vertices, " +
                 std::to_string(model.num_faces()) + " faces, " + std::to_string(model.num_joints()) +
                 " joints");

    BodyPose pose;
    std::string text, appearance, prompt;
    if (!o.pose_path.empty()) {
        io::Npz npz = io::ReadNpz(o.pose_path);
        std::vector<BodyPose> poses = PosesFromNpz(npz);
        if (o.index >= static_cast<int64_t>(poses.size())) {
            throw InputError(o.pose_path, "key 'poses'",
                             "--index " + std::to_string(o.index) + " is out of range: the file holds " +
                                 std::to_string(poses.size()) + " pose(s)");
        }
        pose = poses[o.index];
        if (npz.Has("text")) text = npz.GetString("text");
        if (npz.Has("appearance")) appearance = npz.GetString("appearance");
        if (npz.Has("prompt")) prompt = npz.GetString("prompt");
    }
    PosedBody posed = PoseBody(model, pose);

    Smpl2gsResult result;
    if (o.center) result.center = posed.vertices.colwise().mean().transpose();
    RowMatrixX3d vertices = posed.vertices.rowwise() - result.center.transpose();

    auto t0 = std::chrono::steady_clock::now();
    io::GaussianCloud cloud = BodyToGaussians(model, vertices, o.gaussians);
    result.seconds_gaussians = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    result.num_gaussians = cloud.size();

    char center[128];
    std::snprintf(center, sizeof(center), "center %.9g %.9g %.9g", result.center.x(), result.center.y(),
                  result.center.z());
    cloud.comments = {
        "generator " + cli::VersionString("smpl2gs"),
        OneLine("body " + body_path),
        OneLine("pose " + (o.pose_path.empty() ? std::string("rest")
                                               : o.pose_path + " index " + std::to_string(o.index))),
        SourcePoseComment(pose),
        std::string(center) + " (subtracted from the posed body; the binding refers to the uncentred body)",
        std::string("mode ") + (o.gaussians.mode == GaussianMode::kVertex ? "vertex" : "surface"),
    };
    // The upstream words later tools default to (sdsrefine's subject: the appearance, else the text).
    if (!prompt.empty()) cloud.comments.push_back(OneLine("prompt " + prompt));
    if (!text.empty()) cloud.comments.push_back(OneLine("text " + text));
    if (!appearance.empty()) cloud.comments.push_back(OneLine("appearance " + appearance));

    // The mesh first, the Gaussians last: a failure leaves no Gaussians (the mesh write is itself atomic).
    if (!o.mesh_out.empty()) WriteBodyMesh(o.mesh_out, vertices, model.faces, model.part_labels);
    try {
        io::WriteGaussianPly(o.output, cloud);
    } catch (...) {
        if (!o.mesh_out.empty()) std::remove(o.mesh_out.c_str());
        throw;
    }
    cli::Info("wrote " + std::to_string(cloud.size()) + " Gaussians to " + o.output +
              (o.mesh_out.empty() ? "" : " and the posed mesh to " + o.mesh_out));
    return result;
}

}  // namespace gh::body
