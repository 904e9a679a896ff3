#include "splat/gsrender.h"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <memory>
#include <set>

#include "cli/log.h"
#include "io/error.h"
#include "io/file.h"
#include "io/gaussian_ply.h"
#include "splat/rasterize.h"

namespace gh::splat {
namespace {

std::string Index4(size_t i) {
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%04zu", i);
    return buf;
}

bool SafeStem(const std::string& s) {
    if (s.empty() || s.size() > 100 || s[0] == '.') return false;
    for (char c : s) {
        bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
                  c == '_' || c == '-';
        if (!ok) return false;
    }
    return true;
}

bool EndsWithMp4(const std::string& path) {
    if (path.size() < 4) return false;
    std::string ext = path.substr(path.size() - 4);
    for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return ext == ".mp4";
}

Eigen::Vector3d BoundingBoxCentre(const io::GaussianCloud& cloud) {
    if (cloud.size() == 0) return Eigen::Vector3d::Zero();
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = Eigen::Vector3d::Constant(-INFINITY);
    for (int64_t i = 0; i < cloud.size(); ++i) {
        for (int k = 0; k < 3; ++k) {
            double v = cloud.means[3 * i + k];
            lo[k] = std::min(lo[k], v);
            hi[k] = std::max(hi[k], v);
        }
    }
    return 0.5 * (lo + hi);
}

}  // namespace

void GsrenderOptions::Check() const {
    if (input.empty()) throw UsageError("an input PLY is required");
    if (output_dir.empty() || output_dir == "-") throw UsageError("-o must name an output folder");
    if (cameras_path.empty()) {
        if (orbit < 1 || orbit > 100000) throw UsageError("--orbit must be in [1, 100000]");
        if (!(elevation >= -90 && elevation <= 90))
            throw UsageError("--elevation must lie in [-90, 90] degrees");
        if (!(radius > 0) || !std::isfinite(radius)) throw UsageError("--radius must be a positive number");
        if (!(fov > 0 && fov < 180)) throw UsageError("--fov must lie in (0, 180) degrees");
        if (width < 1 || width > 16384 || height < 1 || height > 16384) {
            throw UsageError("--size / --width / --height must be in [1, 16384]");
        }
        if (has_look_at && !look_at.allFinite()) throw UsageError("--look-at must be three finite numbers");
    }
    for (int k = 0; k < 3; ++k) {
        if (!(background[k] >= 0 && background[k] <= 1))
            throw UsageError("--bg must be three numbers in [0, 1]");
    }
    if (sh_degree < -1 || sh_degree > 3) throw UsageError("--sh-degree must be 0..3 (or -1: the file's)");
    if (!video.empty()) {
        if (video == "-") throw UsageError("--video cannot be stdout");
        if (!EndsWithMp4(video)) throw UsageError("--video must name a .mp4 file");
        if (!(fps > 0 && fps <= 1000)) throw UsageError("--fps must lie in (0, 1000]");
    }
}

std::vector<std::string> ViewStems(const std::vector<Camera>& cameras) {
    std::vector<std::string> stems;
    std::set<std::string> files = {"cameras.json"};
    bool ok = true;
    for (const Camera& c : cameras) {
        if (!SafeStem(c.name)) {
            ok = false;
            break;
        }
        for (const char* suffix : {".png", "_alpha.png", ".exr", "_depth.exr"}) {
            if (!files.insert(c.name + suffix).second) ok = false;
        }
        if (!ok) break;
        stems.push_back(c.name);
    }
    if (ok) return stems;
    stems.clear();
    for (size_t i = 0; i < cameras.size(); ++i) stems.push_back(Index4(i));
    return stems;
}

GsrenderResult RunGsrender(const GsrenderOptions& o) {
    o.Check();
    GsrenderResult result;

    // Validate every input before any work or output.
    std::vector<Camera> cameras;
    if (!o.cameras_path.empty()) cameras = ReadCamerasJson(o.cameras_path);
    io::GaussianCloud cloud = io::ReadGaussianPly(o.input);
    result.num_gaussians = cloud.size();
    cli::Verbose(o.input + ": " + std::to_string(cloud.size()) + " Gaussians, SH degree " +
                 std::to_string(cloud.sh_degree));
    if (o.cameras_path.empty()) {
        result.look_at = o.has_look_at ? o.look_at : BoundingBoxCentre(cloud);
        cameras = OrbitCameras(o.orbit, o.elevation, o.radius, result.look_at, o.fov, o.width, o.height);
        char buf[160];
        std::snprintf(buf, sizeof(buf),
                      "%d orbit views, look-at %.4g %.4g %.4g, radius %g, elevation %g, fov %g", o.orbit,
                      result.look_at.x(), result.look_at.y(), result.look_at.z(), o.radius, o.elevation,
                      o.fov);
        cli::Verbose(buf);
    } else if (!o.video.empty()) {
        for (size_t i = 1; i < cameras.size(); ++i) {
            if (cameras[i].width != cameras[0].width || cameras[i].height != cameras[0].height) {
                throw InputError(
                    o.cameras_path, "cameras[" + std::to_string(i) + "]",
                    "has a different size from cameras[0]; --video needs one size for every view");
            }
        }
    }
    const std::vector<std::string> stems = ViewStems(cameras);
    bool renamed = false;
    for (size_t i = 0; i < cameras.size(); ++i) renamed = renamed || stems[i] != cameras[i].name;
    if (renamed) {
        cli::Info("camera names are not all safe, distinct file names: views are numbered 0000, 0001, …");
    }

    // Outputs: fail on an unwritable folder or a missing encoder before rendering.
    io::StagedFolder stage(o.output_dir);  // every view, depth map and cameras.json, or none
    std::unique_ptr<io::Mp4Writer> video;
    if (!o.video.empty()) {
        io::AtomicFile(o.video).CheckWritable();
        video = std::make_unique<io::Mp4Writer>(o.video, cameras[0].width, cameras[0].height, o.fps);
    }

    RenderOptions ropt;
    ropt.background = o.background.cast<float>();
    ropt.antialiased = o.antialiased;
    ropt.sh_degree = o.sh_degree;
    const GaussianView view = ViewOf(cloud);

    ropt.depth_outputs = o.write_exr;  // D and ED go only to the EXR files

    cli::Progress progress("rendering", static_cast<int64_t>(cameras.size()), "views");
    RenderOutput out;  // one set of buffers for every view
    for (size_t i = 0; i < cameras.size(); ++i) {
        Camera& cam = cameras[i];
        cam.name = stems[i];
        Render(view, cam, ropt, nullptr, &out);
        const int w = cam.width, h = cam.height;
        const size_t n = static_cast<size_t>(w) * h;
        const size_t n_depth = o.write_exr ? n : 0;
        if (out.width != w || out.height != h || out.rgb.size() != 3 * n || out.alpha.size() != n ||
            out.depth.size() != n_depth || out.depth_expected.size() != n_depth) {
            throw Error("internal error: the renderer returned images of the wrong size for view " +
                        stems[i]);
        }
        if (o.write_png) {
            io::WritePng8(stage.File(stems[i] + ".png"), w, h, 3, out.rgb.data(), o.transfer);
            io::WritePng8(stage.File(stems[i] + "_alpha.png"), w, h, 1, out.alpha.data(),
                          io::Transfer::kLinear);
        }
        if (o.write_exr) {
            const float* rgb = out.rgb.data();
            io::WriteExr(stage.File(stems[i] + ".exr"), w, h,
                         {{"R", rgb, 3}, {"G", rgb + 1, 3}, {"B", rgb + 2, 3}});
            io::WriteExr(stage.File(stems[i] + "_depth.exr"), w, h,
                         {{"Z", out.depth_expected.data(), 1}, {"D", out.depth.data(), 1}});
        }
        if (video) video->Add(out.rgb.data(), o.transfer);
        progress.Advance();
    }
    progress.Finish();
    WriteCamerasJson(stage.File("cameras.json"), cameras);

    if (video) video->Commit();
    try {
        stage.Publish();
    } catch (...) {
        if (!o.video.empty()) std::remove(o.video.c_str());
        throw;
    }
    result.cameras = std::move(cameras);
    cli::Info("wrote " + std::to_string(result.cameras.size()) +
              (result.cameras.size() == 1 ? " view of " : " views of ") + std::to_string(cloud.size()) +
              " Gaussians to " + o.output_dir + (o.video.empty() ? "" : " and " + o.video));
    return result;
}

}  // namespace gh::splat
