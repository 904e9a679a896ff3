#include "splat/camera.h"

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "io/error.h"
#include "io/file.h"

namespace gh::splat {
namespace {

using nlohmann::json;

constexpr double kPi = 3.14159265358979323846;
constexpr int kMaxSize = 16384;
constexpr double kRotationTolerance = 1e-4;

double Radians(double degrees) { return degrees * kPi / 180.0; }

// Validation helpers: each names the JSON path of the offending value.
class Checker {
  public:
    explicit Checker(std::string source) : source_(std::move(source)) {}

    [[noreturn]] void Fail(const std::string& path, const std::string& message) const {
        throw InputError(source_, path, message);
    }

    const json& Member(const json& object, const std::string& key, const std::string& path) const {
        auto it = object.find(key);
        if (it == object.end()) Fail(path, "is missing");
        return *it;
    }

    double Number(const json& value, const std::string& path) const {
        if (!value.is_number()) Fail(path, "must be a number, got " + std::string(value.type_name()));
        double v = value.get<double>();
        if (!std::isfinite(v)) Fail(path, "must be a finite number");
        return v;
    }

    double PositiveNumber(const json& value, const std::string& path) const {
        if (!value.is_number() || !std::isfinite(value.get<double>()) || !(value.get<double>() > 0)) {
            Fail(path, "must be a positive finite number");
        }
        return value.get<double>();
    }

    int Size(const json& value, const std::string& path) const {
        const std::string range = "must be an integer in [1, " + std::to_string(kMaxSize) + "]";
        if (!value.is_number()) Fail(path, range);
        double v = value.get<double>();
        if (!std::isfinite(v) || v != std::floor(v) || v < 1 || v > kMaxSize) Fail(path, range);
        return static_cast<int>(v);
    }

  private:
    std::string source_;
};

Camera ParseCamera(const json& j, size_t index, const Checker& check) {
    const std::string path = "cameras[" + std::to_string(index) + "]";
    if (!j.is_object()) check.Fail(path, "must be an object");
    Camera cam;
    auto name = j.find("name");
    if (name == j.end()) {
        char buf[32];
        std::snprintf(buf, sizeof(buf), "%04zu", index);
        cam.name = buf;
    } else {
        if (!name->is_string()) check.Fail(path + ".name", "must be a string");
        cam.name = name->get<std::string>();
    }
    cam.width = check.Size(check.Member(j, "width", path + ".width"), path + ".width");
    cam.height = check.Size(check.Member(j, "height", path + ".height"), path + ".height");
    cam.fx = check.PositiveNumber(check.Member(j, "fx", path + ".fx"), path + ".fx");
    cam.fy = check.PositiveNumber(check.Member(j, "fy", path + ".fy"), path + ".fy");
    cam.cx = check.Number(check.Member(j, "cx", path + ".cx"), path + ".cx");
    cam.cy = check.Number(check.Member(j, "cy", path + ".cy"), path + ".cy");

    const std::string mpath = path + ".world_to_camera";
    const json& m = check.Member(j, "world_to_camera", mpath);
    if (!m.is_array() || m.size() != 4) check.Fail(mpath, "must be a 4×4 array of rows");
    for (int r = 0; r < 4; ++r) {
        const std::string rpath = mpath + "[" + std::to_string(r) + "]";
        if (!m[r].is_array() || m[r].size() != 4) check.Fail(rpath, "must be an array of 4 numbers");
        for (int c = 0; c < 4; ++c) {
            cam.world_to_camera(r, c) = check.Number(m[r][c], rpath + "[" + std::to_string(c) + "]");
        }
    }
    if (cam.world_to_camera.row(3) != Eigen::RowVector4d(0, 0, 0, 1)) {
        check.Fail(mpath + "[3]", "must be [0, 0, 0, 1]");
    }
    Eigen::Matrix3d rot = cam.rotation();
    double err = (rot * rot.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    if (!(err <= kRotationTolerance)) {
        char buf[160];
        std::snprintf(buf, sizeof(buf), "rotation is not orthonormal (max |R Rᵀ − I| = %.3g, tolerance %g)",
                      err, kRotationTolerance);
        check.Fail(mpath, buf);
    }
    if (rot.determinant() < 0) check.Fail(mpath, "rotation is a reflection (determinant −1)");
    return cam;
}

}  // namespace

double Camera::fov_x() const { return 2.0 * std::atan(width / (2.0 * fx)); }
double Camera::fov_y() const { return 2.0 * std::atan(height / (2.0 * fy)); }

Camera OrbitCamera(double azimuth_deg, double elevation_deg, double radius, const Eigen::Vector3d& look_at,
                   double fov_y_deg, int width, int height) {
    if (!(radius > 0) || !std::isfinite(radius)) throw Error("orbit camera: radius must be positive");
    if (!(elevation_deg >= -90 && elevation_deg <= 90))
        throw Error("orbit camera: elevation must lie in [-90, 90]");
    if (!(fov_y_deg > 0 && fov_y_deg < 180)) throw Error("orbit camera: field of view must lie in (0, 180)");
    if (width < 1 || height < 1) throw Error("orbit camera: width and height must be positive");
    const double az = Radians(azimuth_deg), el = Radians(elevation_deg);
    const Eigen::Vector3d dir(std::cos(el) * std::sin(az), std::sin(el), std::cos(el) * std::cos(az));
    const Eigen::Vector3d position = look_at + radius * dir;
    // OpenCV axes: z forward (toward look_at), x right = normalize(z × up) with up = +Y. Written in closed
    // form (it equals (cos az, 0, −sin az) for |el| < 90°) so the poles are not degenerate. At az = 0 the
    // camera sits on +Z, x points to +X: facing the body, its left (+X) appears on the image's right.
    const Eigen::Vector3d z = -dir;
    const Eigen::Vector3d x(std::cos(az), 0.0, -std::sin(az));
    const Eigen::Vector3d y = z.cross(x);  // down (−Y at el = 0)

    Camera cam;
    cam.width = width;
    cam.height = height;
    cam.fy = cam.fx = (height / 2.0) / std::tan(Radians(fov_y_deg) / 2.0);
    cam.cx = width / 2.0;
    cam.cy = height / 2.0;
    Eigen::Matrix3d rot;
    rot.row(0) = x.transpose();
    rot.row(1) = y.transpose();
    rot.row(2) = z.transpose();
    cam.world_to_camera.setIdentity();
    cam.world_to_camera.topLeftCorner<3, 3>() = rot;
    cam.world_to_camera.topRightCorner<3, 1>() = -rot * position;
    return cam;
}

std::vector<Camera> OrbitCameras(int count, double elevation_deg, double radius,
                                 const Eigen::Vector3d& look_at, double fov_y_deg, int width, int height) {
    std::vector<Camera> cams;
    cams.reserve(count > 0 ? count : 0);
    for (int i = 0; i < count; ++i) {
        Camera cam = OrbitCamera(360.0 * i / count, elevation_deg, radius, look_at, fov_y_deg, width, height);
        char buf[32];
        std::snprintf(buf, sizeof(buf), "%04d", i);
        cam.name = buf;
        cams.push_back(std::move(cam));
    }
    return cams;
}

std::vector<Camera> ParseCamerasJson(const std::string& text, const std::string& source) {
    json root;
    try {
        root = json::parse(text);
    } catch (const json::parse_error& e) {
        std::string what = e.what();
        auto pos = what.find("] ");  // drop nlohmann's "[json.exception.parse_error.101] " prefix
        throw InputError(source, "",
                         "invalid JSON: " + (pos == std::string::npos ? what : what.substr(pos + 2)));
    }
    Checker check(source);
    if (!root.is_object()) check.Fail("", "must hold a JSON object {\"cameras\": [...]}");
    const json& list = check.Member(root, "cameras", "cameras");
    if (!list.is_array()) check.Fail("cameras", "must be an array");
    if (list.empty()) check.Fail("cameras", "is empty");
    std::vector<Camera> cams;
    cams.reserve(list.size());
    for (size_t i = 0; i < list.size(); ++i) cams.push_back(ParseCamera(list[i], i, check));
    return cams;
}

std::vector<Camera> ReadCamerasJson(const std::string& path) {
    return ParseCamerasJson(io::ReadFileBytes(path), path);
}

std::string CamerasToJson(const std::vector<Camera>& cameras) {
    // One camera per entry, matrix rows on one line each; nlohmann prints doubles in their shortest
    // round-trip form.
    auto num = [](double v) {
        if (!std::isfinite(v)) throw Error("cameras.json: cannot write a non-finite camera value");
        return json(v == 0 ? 0.0 : v).dump();  // no "-0.0"
    };
    std::ostringstream s;
    s << "{\n  \"cameras\": [";
    for (size_t i = 0; i < cameras.size(); ++i) {
        const Camera& c = cameras[i];
        const std::string name = json(c.name).dump(-1, ' ', false, json::error_handler_t::replace);
        s << (i ? ",\n" : "\n") << "    {\"name\": " << name << ", \"width\": " << c.width
          << ", \"height\": " << c.height << ", \"fx\": " << num(c.fx) << ", \"fy\": " << num(c.fy)
          << ", \"cx\": " << num(c.cx) << ", \"cy\": " << num(c.cy) << ",\n     \"world_to_camera\": [";
        for (int r = 0; r < 4; ++r) {
            s << (r ? ",\n                         [" : "[");
            for (int col = 0; col < 4; ++col) {
                if (r == 3) {
                    s << (col ? ", " : "") << (col == 3 ? "1" : "0");
                } else {
                    s << (col ? ", " : "") << num(c.world_to_camera(r, col));
                }
            }
            s << "]";
        }
        s << "]}";
    }
    s << (cameras.empty() ? "]\n}\n" : "\n  ]\n}\n");
    return s.str();
}

void WriteCamerasJson(const std::string& path, const std::vector<Camera>& cameras) {
    io::WriteFileAtomic(path, CamerasToJson(cameras));
}

}  // namespace gh::splat
