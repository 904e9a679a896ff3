// Cameras (DESIGN.md §3): OpenCV pinhole — x right, y down, z forward; world-to-camera [R|t]; intrinsics
// fx, fy, cx, cy; pixel centres at integer + 0.5 (pixel (i, j) covers [i, i+1) × [j, j+1), centre i + 0.5).
// Orbit cameras: azimuth 0° in front of the body (on +Z, looking toward −Z), positive azimuth turns toward
// the body's left (+X), positive elevation above, looking at `look_at`, world up +Y.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace gh::splat {

struct Camera {
    std::string name;
    int width = 0;
    int height = 0;
    double fx = 0, fy = 0, cx = 0, cy = 0;
    Eigen::Matrix4d world_to_camera = Eigen::Matrix4d::Identity();

    Eigen::Matrix3d rotation() const { return world_to_camera.topLeftCorner<3, 3>(); }
    Eigen::Vector3d translation() const { return world_to_camera.topRightCorner<3, 1>(); }
    Eigen::Vector3d center() const { return -rotation().transpose() * translation(); }  // in world
    double fov_x() const;                                                               // radians
    double fov_y() const;
};

// A camera on a sphere around `look_at`; `fov_y_deg` is the vertical field of view; square pixels, principal
// point at the image centre (cx = width / 2, cy = height / 2).
Camera OrbitCamera(double azimuth_deg, double elevation_deg, double radius, const Eigen::Vector3d& look_at,
                   double fov_y_deg, int width, int height);
// `count` azimuths evenly over 360° starting at 0°, named "0000", "0001", ….
std::vector<Camera> OrbitCameras(int count, double elevation_deg, double radius,
                                 const Eigen::Vector3d& look_at, double fov_y_deg, int width, int height);

// cameras.json (DESIGN.md §6): {"cameras": [{"name", "width", "height", "fx", "fy", "cx", "cy",
// "world_to_camera": 4×4 row-major}]}. Reading validates every field (types, finite, positive sizes and focal
// lengths, a rotation that is orthonormal to 1e-4, last row 0 0 0 1) and throws InputError naming the file
// and the JSON path ("cameras[3].fx").
std::vector<Camera> ReadCamerasJson(const std::string& path);
std::vector<Camera> ParseCamerasJson(const std::string& text, const std::string& source);
std::string CamerasToJson(const std::vector<Camera>& cameras);
void WriteCamerasJson(const std::string& path, const std::vector<Camera>& cameras);  // atomic

}  // namespace gh::splat
