#include "refine/focal_depth.h"

#include <embree3/rtcore.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <optional>
#include <string_view>

#include "body/mesh_io.h"
#include "body/pose_io.h"
#include "io/error.h"
#include "io/npz.h"
#include "io/ply.h"
#include "refine/skeleton.h"

namespace gh::refine {
namespace fs = std::filesystem;

// ---- Mesh regions ----

std::vector<uint8_t> FaceRegions(const body::RowMatrixX3i& faces, const std::vector<uint8_t>& sub_labels) {
    auto region_of = [&](int32_t v) -> int {
        const uint8_t s =
            v >= 0 && v < static_cast<int32_t>(sub_labels.size()) ? sub_labels[v] : uint8_t{body::kNoSub};
        if (s == body::kLeftHand || s == body::kRightHand) return static_cast<int>(MeshRegion::kHand);
        if (s == body::kFace) return static_cast<int>(MeshRegion::kFace);
        return static_cast<int>(MeshRegion::kMain);
    };
    std::vector<uint8_t> out(static_cast<size_t>(faces.rows()));
    for (Eigen::Index f = 0; f < faces.rows(); ++f) {
        const int a = region_of(faces(f, 0)), b = region_of(faces(f, 1)), c = region_of(faces(f, 2));
        const int majority = (a == b || a == c) ? a : (b == c ? b : static_cast<int>(MeshRegion::kMain));
        out[f] = static_cast<uint8_t>(majority);
    }
    return out;
}

BoundMesh MakeBoundMesh(const body::BodyModel& model, const body::RowMatrixX3d& vertices,
                        std::string source) {
    if (vertices.rows() != model.num_vertices()) {
        throw Error(source + ": " + std::to_string(vertices.rows()) + " vertices, the body model " +
                    model.source + " has " + std::to_string(model.num_vertices()));
    }
    BoundMesh mesh;
    mesh.source = std::move(source);
    mesh.vertices = vertices;
    mesh.faces = model.faces;
    mesh.part_labels = model.part_labels;
    mesh.sub_labels = model.sub_labels;
    mesh.face_region = FaceRegions(mesh.faces, mesh.sub_labels);
    return mesh;
}

// ---- LoadBoundMesh ----
namespace {

// The text after "KEY " of the first header comment that starts with it.
std::optional<std::string> Comment(const io::GaussianCloud& cloud, const std::string& key) {
    const std::string prefix = key + " ";
    for (const std::string& c : cloud.comments) {
        if (c.compare(0, prefix.size(), prefix) == 0) return c.substr(prefix.size());
    }
    return std::nullopt;
}

// A file named in a header comment: as written (relative to the working folder, as smpl2gs was run), else
// beside the PLY.
std::string ResolveBeside(const std::string& name, const std::string& ply_path) {
    std::error_code ec;
    if (fs::exists(name, ec)) return name;
    const fs::path p(name);
    if (p.is_relative()) {
        const fs::path beside = fs::path(ply_path).parent_path() / p;
        if (fs::exists(beside, ec)) return beside.string();
    }
    return name;
}

// `body_override`, else the "body" comment (must exist when given), else the default search.
std::string BodyPathFor(const io::GaussianCloud& cloud, const std::string& ply_path,
                        const std::string& body_override, bool comment_required) {
    if (!body_override.empty()) return body::ResolveBodyModelPath(body_override);
    const std::optional<std::string> comment = Comment(cloud, "body");
    if (!comment) {
        if (comment_required) {
            throw InputError(ply_path, "comment 'body'",
                             "is missing; pass --body MODEL.npz or --mesh MESH.ply");
        }
        return body::ResolveBodyModelPath("");
    }
    const std::string path = ResolveBeside(*comment, ply_path);
    std::error_code ec;
    if (!fs::is_regular_file(path, ec)) {
        throw InputError(ply_path, "comment 'body'",
                         "names '" + *comment + "', which does not exist; pass --body MODEL.npz");
    }
    return path;
}

body::BodyPose PoseFromComment(const io::GaussianCloud& cloud, const std::string& ply_path,
                               std::string* what) {
    if (std::optional<body::BodyPose> pose = body::ParseSourcePoseComment(cloud.comments, ply_path)) {
        *what = "the PLY's source_pose comment";
        return *pose;
    }
    const std::optional<std::string> comment = Comment(cloud, "pose");
    if (!comment) throw InputError(ply_path, "comment 'pose'", "is missing; pass --mesh MESH.ply");
    if (*comment == "rest") {
        *what = "rest pose";
        return {};
    }
    const size_t at = comment->rfind(" index ");
    if (at == std::string::npos || at == 0) {
        throw InputError(ply_path, "comment 'pose'",
                         "'" + *comment + "' is neither 'rest' nor 'FILE index I'; pass --mesh MESH.ply");
    }
    const std::string file = comment->substr(0, at), index_text = comment->substr(at + 7);
    char* end = nullptr;
    const long long index = std::strtoll(index_text.c_str(), &end, 10);
    if (index_text.empty() || *end != '\0' || index < 0) {
        throw InputError(ply_path, "comment 'pose'",
                         "has a bad index '" + index_text + "'; pass --mesh MESH.ply");
    }
    if (file == "-") {
        throw InputError(ply_path, "comment 'pose'",
                         "the pose came from stdin and cannot be read again; pass --mesh MESH.ply");
    }
    const std::string path = ResolveBeside(file, ply_path);
    std::error_code ec;
    if (!fs::is_regular_file(path, ec)) {
        throw InputError(ply_path, "comment 'pose'",
                         "names '" + file + "', which does not exist; pass --mesh MESH.ply");
    }
    const std::vector<body::BodyPose> poses = body::PosesFromNpz(io::ReadNpz(path));
    if (index >= static_cast<long long>(poses.size())) {
        throw InputError(ply_path, "comment 'pose'",
                         "index " + index_text + " is out of range: " + path + " holds " +
                             std::to_string(poses.size()) + " pose(s)");
    }
    *what = path + " index " + index_text;
    return poses[static_cast<size_t>(index)];
}

Eigen::Vector3d CenterFromComment(const io::GaussianCloud& cloud, const std::string& ply_path) {
    const std::optional<std::string> comment = Comment(cloud, "center");
    if (!comment) throw InputError(ply_path, "comment 'center'", "is missing; pass --mesh MESH.ply");
    Eigen::Vector3d c;
    const char* s = comment->c_str();
    for (int k = 0; k < 3; ++k) {
        char* end = nullptr;
        c[k] = std::strtod(s, &end);
        if (end == s || !std::isfinite(c[k])) {
            throw InputError(ply_path, "comment 'center'",
                             "'" + *comment + "' does not start with three numbers; pass --mesh MESH.ply");
        }
        s = end;
    }
    return c;
}

std::string Lower(std::string s) {
    for (char& ch : s) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    return s;
}

// The mesh PLY through io/ply: faces exactly in file order (the binding's face ids), `part` when present.
body::TriangleMesh ReadMeshPly(const std::string& path, std::vector<uint8_t>* part) {
    std::error_code ec;
    if (!fs::is_regular_file(path, ec)) throw InputError(path, "", "no such mesh file");
    const io::PlyFile ply = io::ReadPly(path);
    const io::PlyElement& vertex = ply.Element("vertex");
    const io::PlyElement& face = ply.Element("face");
    body::TriangleMesh mesh;
    const int64_t V = vertex.count();
    mesh.vertices.resize(V, 3);
    const char* axes[3] = {"x", "y", "z"};
    for (int k = 0; k < 3; ++k) {
        const std::vector<double> col = vertex.Column<double>(axes[k], path);
        for (int64_t v = 0; v < V; ++v) {
            if (!std::isfinite(col[v])) {
                throw InputError(path, "vertex " + std::to_string(v), "has a non-finite coordinate");
            }
            mesh.vertices(v, k) = col[v];
        }
    }
    if (vertex.Has("part")) *part = vertex.Column<uint8_t>("part", path);
    const std::string list = face.Has("vertex_indices") ? "vertex_indices" : "vertex_index";
    const std::vector<std::vector<int64_t>> rows = face.ListColumn(list, path);
    mesh.faces.resize(static_cast<Eigen::Index>(rows.size()), 3);
    for (size_t f = 0; f < rows.size(); ++f) {
        if (rows[f].size() != 3) {
            throw InputError(path, "face " + std::to_string(f),
                             "has " + std::to_string(rows[f].size()) +
                                 " corners; the binding needs the triangles smpl2gs --mesh-out wrote");
        }
        for (int k = 0; k < 3; ++k) {
            if (rows[f][k] < 0 || rows[f][k] >= V) {
                throw InputError(path, "face " + std::to_string(f),
                                 "indexes vertex " + std::to_string(rows[f][k]) + " of " + std::to_string(V));
            }
            mesh.faces(static_cast<Eigen::Index>(f), k) = static_cast<int32_t>(rows[f][k]);
        }
    }
    if (rows.empty()) throw InputError(path, "", "holds no triangle");
    return mesh;
}

}  // namespace

BoundMesh LoadBoundMesh(const io::GaussianCloud& cloud, const std::string& ply_path,
                        const std::string& body_override, const std::string& mesh_override) {
    BoundMesh mesh;
    if (mesh_override.empty()) {
        // Order of the checks: the cheap comments first, so a PLY without them fails before any model loads.
        std::string pose_what;
        const std::string body_path = BodyPathFor(cloud, ply_path, body_override, /*comment_required=*/true);
        const body::BodyPose pose = PoseFromComment(cloud, ply_path, &pose_what);
        const Eigen::Vector3d center = CenterFromComment(cloud, ply_path);
        const body::BodyModel model = body::LoadBodyModel(body_path);
        const body::PosedBody posed = body::PoseBody(model, pose);
        mesh = MakeBoundMesh(model, posed.vertices.rowwise() - center.transpose(),
                             ply_path + " (body " + body_path + ", " + pose_what + ")");
        mesh.center = center;
        mesh.keypoints = OpenPoseKeypoints(posed, center);
    } else {
        std::vector<uint8_t> part;
        const body::TriangleMesh tri = Lower(fs::path(mesh_override).extension().string()) == ".ply"
                                           ? ReadMeshPly(mesh_override, &part)
                                           : body::ReadTriangleMesh(mesh_override);
        const std::string body_path = BodyPathFor(cloud, ply_path, body_override, /*comment_required=*/false);
        const body::BodyModel model = body::LoadBodyModel(body_path);
        if (tri.vertices.rows() != model.num_vertices() || tri.faces.rows() != model.num_faces()) {
            throw InputError(mesh_override, "",
                             "has " + std::to_string(tri.vertices.rows()) + " vertices and " +
                                 std::to_string(tri.faces.rows()) + " faces, the body model " + body_path +
                                 " has " + std::to_string(model.num_vertices()) + " and " +
                                 std::to_string(model.num_faces()) +
                                 " (the hand and face labels come from the model); pass the mesh smpl2gs "
                                 "--mesh-out wrote with " +
                                 ply_path);
        }
        for (Eigen::Index f = 0; f < tri.faces.rows(); ++f) {
            if (tri.faces.row(f) != model.faces.row(f)) {
                throw InputError(mesh_override, "face " + std::to_string(f),
                                 "differs from the body model's (" + body_path +
                                     "): the binding's face ids would point elsewhere");
            }
        }
        mesh = MakeBoundMesh(model, tri.vertices, mesh_override);
        if (static_cast<int64_t>(part.size()) == tri.vertices.rows()) mesh.part_labels = std::move(part);
        if (Comment(cloud, "center")) mesh.center = CenterFromComment(cloud, ply_path);
    }
    CheckBinding(cloud, mesh, ply_path);
    return mesh;
}

void CheckBinding(const io::GaussianCloud& cloud, const BoundMesh& mesh, const std::string& ply_path) {
    const io::GaussianBinding& b = cloud.binding;
    const int64_t n = cloud.size();
    if (b.empty()) {
        throw InputError(
            ply_path, "property 'bind_face'",
            "is missing: the focal depth loss needs the Gaussians' body binding (smpl2gs writes it)");
    }
    if (static_cast<int64_t>(b.face.size()) != n || static_cast<int64_t>(b.b0.size()) != n ||
        static_cast<int64_t>(b.b1.size()) != n || static_cast<int64_t>(b.offset.size()) != n) {
        throw InputError(ply_path, "property 'bind_face'", "the binding does not have one row per Gaussian");
    }
    const int64_t F = mesh.num_faces();
    std::vector<double> dist(static_cast<size_t>(n));
    for (int64_t i = 0; i < n; ++i) {
        const int32_t f = b.face[i];
        if (f < 0 || f >= F) {
            throw InputError(ply_path, "property 'bind_face'",
                             "row " + std::to_string(i) + " is " + std::to_string(f) + ", but the mesh (" +
                                 mesh.source + ") has " + std::to_string(F) + " faces");
        }
        const Eigen::Vector3d p0 = mesh.vertices.row(mesh.faces(f, 0)),
                              p1 = mesh.vertices.row(mesh.faces(f, 1)),
                              p2 = mesh.vertices.row(mesh.faces(f, 2));
        const Eigen::Vector3d nrm = (p1 - p0).cross(p2 - p0);
        const double w0 = b.b0[i], w1 = b.b1[i];
        Eigen::Vector3d p = w0 * p0 + w1 * p1 + (1 - w0 - w1) * p2;
        if (nrm.squaredNorm() > 0) p += b.offset[i] * nrm.normalized();
        const Eigen::Vector3d mean(cloud.means[3 * i], cloud.means[3 * i + 1], cloud.means[3 * i + 2]);
        dist[i] = (mean - p).norm();
    }
    if (n == 0) return;
    std::nth_element(dist.begin(), dist.begin() + n / 2, dist.end());
    const double median = dist[n / 2];
    if (!(median <= 0.05)) {
        throw InputError(ply_path, "property 'bind_face'",
                         "the Gaussians lie a median " + std::to_string(median) +
                             " m from their bound points on " + mesh.source +
                             ": wrong body model, pose or mesh (pass --body or --mesh)");
    }
}

// ---- Embree ----

struct MeshDepthRenderer::Impl {
    RTCDevice device = nullptr;
    // The three subsets; main_faces / hand_faces map a subset scene's primID to the mesh face.
    RTCScene body = nullptr, hands = nullptr, main = nullptr;
    Eigen::AlignedBox3d body_box, hand_box, main_box;
    std::vector<uint8_t> face_region;
    int64_t hand_faces = 0, main_faces = 0;

    ~Impl() {
        for (RTCScene s : {body, hands, main}) {
            if (s) rtcReleaseScene(s);
        }
        if (device) rtcReleaseDevice(device);
    }
};

namespace {

void ThrowOnDeviceError(RTCDevice device, const char* what) {
    const RTCError e = rtcGetDeviceError(device);
    if (e != RTC_ERROR_NONE)
        throw Error(std::string("Embree: ") + what + " failed (error " + std::to_string(e) + ")");
}

// A committed scene of the faces with `keep(face)`, and their bounding box.
template <class Keep>
RTCScene BuildScene(RTCDevice device, const BoundMesh& mesh, Keep keep, Eigen::AlignedBox3d* box,
                    int64_t* count) {
    RTCScene scene = rtcNewScene(device);
    // ROBUST: no cracks along shared edges (a ray through an edge must hit one of its faces).
    rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);
    rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_HIGH);
    std::vector<int32_t> faces;
    for (int f = 0; f < mesh.num_faces(); ++f) {
        if (keep(f)) faces.push_back(f);
    }
    *count = static_cast<int64_t>(faces.size());
    box->setEmpty();
    if (!faces.empty()) {
        RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
        const int V = mesh.num_vertices();
        auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0,
                                                               RTC_FORMAT_FLOAT3, 3 * sizeof(float), V));
        auto* ib = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
            geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), faces.size()));
        ThrowOnDeviceError(device, "buffer allocation");
        for (int v = 0; v < V; ++v) {
            for (int k = 0; k < 3; ++k) vb[3 * v + k] = static_cast<float>(mesh.vertices(v, k));
        }
        for (size_t i = 0; i < faces.size(); ++i) {
            for (int k = 0; k < 3; ++k) {
                const int32_t v = mesh.faces(faces[i], k);
                ib[3 * i + k] = static_cast<unsigned>(v);
                box->extend(mesh.vertices.row(v).transpose());
            }
        }
        rtcCommitGeometry(geom);
        rtcAttachGeometry(scene, geom);
        rtcReleaseGeometry(geom);
    }
    rtcCommitScene(scene);
    ThrowOnDeviceError(device, "scene build");
    return scene;
}

// The pixel columns [x0, x1) and rows [y0, y1) whose centres can see `box` (the whole image when part of the
// box is behind the camera's near plane).
struct PixelRect {
    int x0 = 0, x1 = 0, y0 = 0, y1 = 0;
};
PixelRect ProjectedRect(const Eigen::AlignedBox3d& box, const splat::Camera& cam, double near_plane) {
    PixelRect r;
    if (box.isEmpty()) return r;
    const Eigen::Matrix3d R = cam.rotation();
    const Eigen::Vector3d t = cam.translation();
    double u0 = INFINITY, u1 = -INFINITY, v0 = INFINITY, v1 = -INFINITY;
    bool in_front = true;
    for (int c = 0; c < 8; ++c) {
        const Eigen::Vector3d p = R * box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(c)) + t;
        if (p.z() <= near_plane) {
            in_front = false;
            break;
        }
        const double u = cam.fx * p.x() / p.z() + cam.cx, v = cam.fy * p.y() / p.z() + cam.cy;
        u0 = std::min(u0, u), u1 = std::max(u1, u), v0 = std::min(v0, v), v1 = std::max(v1, v);
    }
    if (!in_front) return {0, cam.width, 0, cam.height};
    // Pixel i's centre i + 0.5 in [u0, u1], one pixel of margin for rounding.
    auto lo = [](double a, int n) {
        return static_cast<int>(std::clamp(std::floor(a - 0.5) - 1, 0.0, double(n)));
    };
    auto hi = [](double a, int n) {
        return static_cast<int>(std::clamp(std::ceil(a - 0.5) + 2, 0.0, double(n)));
    };
    r.x0 = lo(u0, cam.width), r.x1 = hi(u1, cam.width);
    r.y0 = lo(v0, cam.height), r.y1 = hi(v1, cam.height);
    if (r.x0 >= r.x1 || r.y0 >= r.y1) return {};
    return r;
}

// One row's pixels [x0, x1) of `scene`, in packets of 8: depth (0 = miss) and, when `prim` is non-null, the
// hit primitive (RTC_INVALID_GEOMETRY_ID = miss).
void TraceRow(RTCScene scene, const splat::Camera& cam, const Eigen::Matrix3f& Rt,
              const Eigen::Vector3f& origin, int y, int x0, int x1, float near_plane, float* depth,
              unsigned* prim) {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    const float ry = static_cast<float>((y + 0.5 - cam.cy) / cam.fy);
    const float inv_fx = static_cast<float>(1.0 / cam.fx), cx = static_cast<float>(cam.cx);
    for (int x = x0; x < x1; x += 8) {
        RTCRayHit8 rh;
        alignas(32) int valid[8];
        for (int k = 0; k < 8; ++k) {
            const int xi = x + k;
            valid[k] = xi < x1 ? -1 : 0;
            // Direction with camera-space z = 1, so the hit distance t is the depth z itself.
            const Eigen::Vector3f d =
                Rt * Eigen::Vector3f((static_cast<float>(xi) + 0.5f - cx) * inv_fx, ry, 1.f);
            rh.ray.org_x[k] = origin.x();
            rh.ray.org_y[k] = origin.y();
            rh.ray.org_z[k] = origin.z();
            rh.ray.dir_x[k] = d.x();
            rh.ray.dir_y[k] = d.y();
            rh.ray.dir_z[k] = d.z();
            rh.ray.tnear[k] = near_plane;
            rh.ray.tfar[k] = std::numeric_limits<float>::infinity();
            rh.ray.time[k] = 0.f;
            rh.ray.mask[k] = ~0u;
            rh.ray.id[k] = 0;
            rh.ray.flags[k] = 0;
            rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
            rh.hit.primID[k] = RTC_INVALID_GEOMETRY_ID;
            rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
        }
        rtcIntersect8(valid, scene, &context, &rh);
        const int n = std::min(8, x1 - x);
        for (int k = 0; k < n; ++k) {
            const bool hit = rh.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID;
            depth[x + k] = hit ? rh.ray.tfar[k] : 0.f;
            if (prim) prim[x + k] = hit ? rh.hit.primID[k] : RTC_INVALID_GEOMETRY_ID;
        }
    }
}

}  // namespace

MeshDepthRenderer::MeshDepthRenderer(const BoundMesh& mesh) : impl_(std::make_unique<Impl>()) {
    if (mesh.num_faces() == 0) throw Error(mesh.source + ": the mesh has no faces");
    if (static_cast<int>(mesh.face_region.size()) != mesh.num_faces()) {
        throw Error(mesh.source + ": face_region has " + std::to_string(mesh.face_region.size()) +
                    " entries for " + std::to_string(mesh.num_faces()) + " faces");
    }
    if (mesh.faces.minCoeff() < 0 || mesh.faces.maxCoeff() >= mesh.num_vertices()) {
        throw Error(mesh.source + ": face indices out of range");
    }
    Impl& m = *impl_;
    m.device = rtcNewDevice("verbose=0");
    if (!m.device)
        throw Error("Embree: cannot create a device (error " + std::to_string(rtcGetDeviceError(nullptr)) +
                    ")");
    m.face_region = mesh.face_region;
    int64_t all = 0;
    const auto& region = mesh.face_region;
    m.body = BuildScene(
        m.device, mesh, [](int) { return true; }, &m.body_box, &all);
    m.hands = BuildScene(
        m.device, mesh, [&](int f) { return region[f] == uint8_t(MeshRegion::kHand); }, &m.hand_box,
        &m.hand_faces);
    m.main = BuildScene(
        m.device, mesh, [&](int f) { return region[f] == uint8_t(MeshRegion::kMain); }, &m.main_box,
        &m.main_faces);
}

MeshDepthRenderer::~MeshDepthRenderer() = default;
MeshDepthRenderer::MeshDepthRenderer(MeshDepthRenderer&&) noexcept = default;
MeshDepthRenderer& MeshDepthRenderer::operator=(MeshDepthRenderer&&) noexcept = default;

int64_t MeshDepthRenderer::num_hand_faces() const { return impl_->hand_faces; }
int64_t MeshDepthRenderer::num_main_faces() const { return impl_->main_faces; }
Eigen::AlignedBox3d MeshDepthRenderer::hand_bounds() const { return impl_->hand_box; }

void MeshDepthRenderer::Render(const splat::Camera& cam, MeshDepthImages* out, bool main_render,
                               float near_plane) const {
    if (cam.width <= 0 || cam.height <= 0 || !(cam.fx > 0) || !(cam.fy > 0)) {
        throw Error("mesh depth: camera '" + cam.name + "' has no valid size or focal length");
    }
    const Impl& m = *impl_;
    const int W = cam.width, H = cam.height;
    const size_t npix = static_cast<size_t>(W) * H;
    out->width = W;
    out->height = H;
    out->body.resize(npix);
    out->hands.resize(npix);
    out->region.resize(npix);
    if (main_render) {
        out->main.resize(npix);
    } else {
        out->main.clear();  // keeps its capacity
    }
    const Eigen::Matrix3f Rt = cam.rotation().transpose().cast<float>();
    const Eigen::Vector3f origin = cam.center().cast<float>();
    const PixelRect body_rect = ProjectedRect(m.body_box, cam, near_plane);
    const PixelRect hand_rect = ProjectedRect(m.hand_box, cam, near_plane);
    const PixelRect main_rect = ProjectedRect(m.main_box, cam, near_plane);

    // Rows in blocks of 8: about 64 tasks at 512², enough to balance a body that covers a few rows only.
    tbb::parallel_for(tbb::blocked_range<int>(0, H, 8), [&](const tbb::blocked_range<int>& rows) {
        // primIDs of one row: a small stack buffer per block for rows up to 4096 pixels, else one heap row.
        std::array<unsigned, 4096> prim_small;
        std::vector<unsigned> prim_large;
        unsigned* prim = prim_small.data();
        if (W > static_cast<int>(prim_small.size())) {
            prim_large.resize(W);
            prim = prim_large.data();
        }
        for (int y = rows.begin(); y < rows.end(); ++y) {
            float* body = out->body.data() + static_cast<size_t>(y) * W;
            float* hands = out->hands.data() + static_cast<size_t>(y) * W;
            uint8_t* region = out->region.data() + static_cast<size_t>(y) * W;
            std::fill(body, body + W, 0.f);
            std::fill(hands, hands + W, 0.f);
            std::fill(region, region + W, kNoHit);
            if (y >= body_rect.y0 && y < body_rect.y1) {
                TraceRow(m.body, cam, Rt, origin, y, body_rect.x0, body_rect.x1, near_plane, body, prim);
                for (int x = body_rect.x0; x < body_rect.x1; ++x) {
                    if (prim[x] != RTC_INVALID_GEOMETRY_ID) region[x] = m.face_region[prim[x]];
                }
            }
            if (y >= hand_rect.y0 && y < hand_rect.y1) {
                TraceRow(m.hands, cam, Rt, origin, y, hand_rect.x0, hand_rect.x1, near_plane, hands, nullptr);
            }
            if (main_render) {
                float* main = out->main.data() + static_cast<size_t>(y) * W;
                std::fill(main, main + W, 0.f);
                if (y >= main_rect.y0 && y < main_rect.y1) {
                    TraceRow(m.main, cam, Rt, origin, y, main_rect.x0, main_rect.x1, near_plane, main,
                             nullptr);
                }
            }
        }
    });
}

// ---- The loss ----

PearsonTerm PearsonDepthLoss(const float* target, const float* pred, const int32_t* idx, int64_t count,
                             const FocalDepthOptions& options, double weight, float* grad) {
    PearsonTerm term;
    term.pixels = count;
    if (count < std::max<int64_t>(options.min_pixels, 2)) return term;
    // Two passes in double: the means, then the centred sums (no cancellation at depths of metres).
    double st = 0, sp = 0;
    for (int64_t i = 0; i < count; ++i) {
        st += target[idx[i]];
        sp += pred[idx[i]];
    }
    const double mt = st / count, mp = sp / count;
    double stt = 0, spp = 0, stp = 0;
    for (int64_t i = 0; i < count; ++i) {
        const double a = target[idx[i]] - mt, b = pred[idx[i]] - mp;
        stt += a * a;
        spp += b * b;
        stp += a * b;
    }
    const double floor = static_cast<double>(count) * options.min_std * options.min_std;
    if (!(stt > floor) || !(spp > floor)) return term;
    const double inv = 1.0 / std::sqrt(stt * spp);
    const double r = stp * inv;
    term.active = true;
    term.pearson = r;
    term.loss = 0.5 * (1.0 - r);
    if (grad) {
        // ∂L/∂p_i = −½[(t_i − t̄)/√(S_tt S_pp) − r (p_i − p̄)/S_pp]
        const double ca = -0.5 * weight * inv, cb = 0.5 * weight * r / spp;
        for (int64_t i = 0; i < count; ++i) {
            const int32_t p = idx[i];
            grad[p] += static_cast<float>(ca * (target[p] - mt) + cb * (pred[p] - mp));
        }
    }
    return term;
}

void FocalDepthMasks(const MeshDepthImages& mesh, std::vector<int32_t>* hand_pixels,
                     std::vector<int32_t>* main_pixels) {
    const int32_t n = static_cast<int32_t>(static_cast<size_t>(mesh.width) * mesh.height);
    if (mesh.hands.size() != static_cast<size_t>(n) || mesh.region.size() != static_cast<size_t>(n)) {
        throw Error("focal depth: mesh depth images are not " + std::to_string(mesh.width) + "×" +
                    std::to_string(mesh.height));
    }
    // clear() keeps the capacity: the lists stop allocating after the first few views.
    hand_pixels->clear();
    main_pixels->clear();
    for (int32_t p = 0; p < n; ++p) {
        if (mesh.hands[p] > 0) hand_pixels->push_back(p);
        if (mesh.region[p] == static_cast<uint8_t>(MeshRegion::kMain)) main_pixels->push_back(p);
    }
}

FocalDepthTerms FocalDepthLoss(const MeshDepthImages& mesh, const float* ed, const FocalDepthOptions& options,
                               double weight, float* grad_ed, FocalDepthWorkspace* ws) {
    FocalDepthMasks(mesh, &ws->hand_pixels, &ws->main_pixels);
    FocalDepthTerms terms;
    // Seed 001 Eq. 6: the hand term's target is the whole-body depth on the hand-only mask.
    terms.hand = PearsonDepthLoss(mesh.body.data(), ed, ws->hand_pixels.data(),
                                  static_cast<int64_t>(ws->hand_pixels.size()), options, weight, grad_ed);
    // Eq. 7: the visible main body (on it the whole-body depth is the main-only render's).
    terms.main = PearsonDepthLoss(mesh.body.data(), ed, ws->main_pixels.data(),
                                  static_cast<int64_t>(ws->main_pixels.size()), options,
                                  weight * options.lambda_main, grad_ed);
    terms.total = terms.hand.loss + options.lambda_main * terms.main.loss;  // Eq. 8
    return terms;
}

FocalDepthTerms FocalDepth(const MeshDepthRenderer& renderer, const splat::Camera& camera,
                           const std::vector<float>& ed, const FocalDepthOptions& options, double weight,
                           std::vector<float>* grad_ed, FocalDepthWorkspace* ws, float near_plane) {
    const size_t npix = static_cast<size_t>(camera.width) * camera.height;
    if (ed.size() != npix) {
        throw Error("focal depth: ED has " + std::to_string(ed.size()) + " pixels, camera '" + camera.name +
                    "' is " + std::to_string(camera.width) + "×" + std::to_string(camera.height) +
                    " (render with RenderOptions::depth_outputs)");
    }
    if (grad_ed) {
        if (grad_ed->empty()) grad_ed->assign(npix, 0.f);
        if (grad_ed->size() != npix) {
            throw Error("focal depth: the ED gradient buffer has " + std::to_string(grad_ed->size()) +
                        " pixels, expected " + std::to_string(npix));
        }
    }
    renderer.Render(camera, &ws->mesh, false, near_plane);
    return FocalDepthLoss(ws->mesh, ed.data(), options, weight, grad_ed ? grad_ed->data() : nullptr, ws);
}

}  // namespace gh::refine
