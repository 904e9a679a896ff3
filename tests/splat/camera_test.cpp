// Orbit-camera conventions (DESIGN.md §3) and the cameras.json wire format (§6).
#include "splat/camera.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "io/error.h"

namespace gh::splat {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Pixel coordinates (u, v) of a world point, and its camera-space depth.
Eigen::Vector3d Project(const Camera& c, const Eigen::Vector3d& world) {
    Eigen::Vector3d p = c.rotation() * world + c.translation();
    return {c.fx * p.x() / p.z() + c.cx, c.fy * p.y() / p.z() + c.cy, p.z()};
}

const Eigen::Vector3d kLookAt(0.1, -0.3, 0.2);

TEST(OrbitCamera, FrontViewSeesTheBodysLeftOnTheImagesRight) {
    Camera c = OrbitCamera(0, 0, 3, kLookAt, 40, 640, 480);
    EXPECT_NEAR((c.center() - (kLookAt + Eigen::Vector3d(0, 0, 3))).norm(), 0, 1e-12);  // on +Z
    Eigen::Vector3d centre = Project(c, kLookAt);
    EXPECT_NEAR(centre.x(), 320, 1e-9);
    EXPECT_NEAR(centre.y(), 240, 1e-9);
    EXPECT_NEAR(centre.z(), 3, 1e-12);
    // The body's left hand (+X) appears on the viewer's right: u > cx.
    Eigen::Vector3d left_hand = Project(c, kLookAt + Eigen::Vector3d(0.5, 0, 0));
    EXPECT_GT(left_hand.x(), c.cx + 10);
    EXPECT_NEAR(left_hand.y(), c.cy, 1e-9);
    // Above the look-at (+Y) is the top half: v < cy.
    Eigen::Vector3d head = Project(c, kLookAt + Eigen::Vector3d(0, 0.5, 0));
    EXPECT_LT(head.y(), c.cy - 10);
    EXPECT_NEAR(head.x(), c.cx, 1e-9);
    // Camera axes in world: x = +X, y = −Y (down), z = −Z (forward).
    EXPECT_NEAR((c.rotation().row(0) - Eigen::RowVector3d(1, 0, 0)).norm(), 0, 1e-12);
    EXPECT_NEAR((c.rotation().row(1) - Eigen::RowVector3d(0, -1, 0)).norm(), 0, 1e-12);
    EXPECT_NEAR((c.rotation().row(2) - Eigen::RowVector3d(0, 0, -1)).norm(), 0, 1e-12);
}

TEST(OrbitCamera, PositiveAzimuthTurnsTowardTheBodysLeft) {
    Camera c = OrbitCamera(90, 0, 2, kLookAt, 40, 64, 64);
    EXPECT_NEAR((c.center() - (kLookAt + Eigen::Vector3d(2, 0, 0))).norm(), 0, 1e-12);  // on +X
    // Standing at the body's left (+X) looking toward −X with Y up, the viewer's right is −Z: the body's
    // back.
    EXPECT_GT(Project(c, kLookAt + Eigen::Vector3d(0, 0, -0.5)).x(), c.cx);
    Camera back = OrbitCamera(180, 0, 2, kLookAt, 40, 64, 64);
    EXPECT_NEAR((back.center() - (kLookAt + Eigen::Vector3d(0, 0, -2))).norm(), 0, 1e-12);
    // From behind, the body's left is on the image's left.
    EXPECT_LT(Project(back, kLookAt + Eigen::Vector3d(0.5, 0, 0)).x(), back.cx);
}

TEST(OrbitCamera, ElevationIsAboveAndLooksAtTheCentre) {
    for (double el : {-90.0, -45.0, 15.0, 60.0, 90.0}) {
        for (double az : {0.0, 33.0, 200.0}) {
            Camera c = OrbitCamera(az, el, 4, kLookAt, 50, 100, 80);
            Eigen::Vector3d centre = c.center();
            EXPECT_NEAR((centre - kLookAt).norm(), 4, 1e-12);
            EXPECT_NEAR(centre.y() - kLookAt.y(), 4 * std::sin(el * kPi / 180), 1e-12);
            Eigen::Vector3d p = Project(c, kLookAt);
            EXPECT_NEAR(p.x(), 50, 1e-9) << az << " " << el;
            EXPECT_NEAR(p.y(), 40, 1e-9) << az << " " << el;
            Eigen::Matrix3d r = c.rotation();
            EXPECT_NEAR((r * r.transpose() - Eigen::Matrix3d::Identity()).norm(), 0, 1e-12);
            EXPECT_NEAR(r.determinant(), 1, 1e-12);
            // World up never points down in the image (v decreases going up), except at the poles.
            if (std::abs(el) < 90) {
                EXPECT_LT(Project(c, kLookAt + Eigen::Vector3d(0, 0.1, 0)).y(), 40);
            }
        }
    }
}

TEST(OrbitCamera, IntrinsicsFromVerticalFov) {
    Camera c = OrbitCamera(0, 0, 3, kLookAt, 60, 300, 200);
    EXPECT_NEAR(c.fy, 100 / std::tan(kPi / 6), 1e-9);
    EXPECT_EQ(c.fx, c.fy);
    EXPECT_EQ(c.cx, 150);
    EXPECT_EQ(c.cy, 100);
    EXPECT_NEAR(c.fov_y(), kPi / 3, 1e-12);
    EXPECT_NEAR(c.fov_x(), 2 * std::atan(150 / c.fx), 1e-12);
    EXPECT_GT(c.fov_x(), c.fov_y());
}

TEST(OrbitCamera, BadArgumentsThrow) {
    EXPECT_THROW(OrbitCamera(0, 0, 0, kLookAt, 40, 8, 8), Error);
    EXPECT_THROW(OrbitCamera(0, 91, 1, kLookAt, 40, 8, 8), Error);
    EXPECT_THROW(OrbitCamera(0, 0, 1, kLookAt, 180, 8, 8), Error);
    EXPECT_THROW(OrbitCamera(0, 0, 1, kLookAt, 40, 0, 8), Error);
}

TEST(OrbitCameras, EvenAzimuthsNamedByIndex) {
    auto cams = OrbitCameras(8, 15, 4, Eigen::Vector3d::Zero(), 40, 32, 32);
    ASSERT_EQ(cams.size(), 8u);
    EXPECT_EQ(cams[0].name, "0000");
    EXPECT_EQ(cams[7].name, "0007");
    for (int i = 0; i < 8; ++i) {
        Eigen::Vector3d c = cams[i].center();
        double az = std::atan2(c.x(), c.z()) * 180 / kPi;
        double expected = 45.0 * i;
        if (expected > 180) expected -= 360;
        EXPECT_NEAR(az, expected, 1e-9) << i;
    }
}

TEST(CamerasJson, RoundTripIsExact) {
    std::vector<Camera> cams = OrbitCameras(5, 17.3, 3.7, Eigen::Vector3d(0.1, 0.2, 0.3), 43.1, 640, 480);
    cams[2].name = "side \"view\"";
    cams[3].cx = 123.456789012345678;
    std::string text = CamerasToJson(cams);
    std::vector<Camera> back = ParseCamerasJson(text, "mem.json");
    ASSERT_EQ(back.size(), cams.size());
    for (size_t i = 0; i < cams.size(); ++i) {
        EXPECT_EQ(back[i].name, cams[i].name);
        EXPECT_EQ(back[i].width, cams[i].width);
        EXPECT_EQ(back[i].height, cams[i].height);
        EXPECT_EQ(back[i].fx, cams[i].fx);
        EXPECT_EQ(back[i].fy, cams[i].fy);
        EXPECT_EQ(back[i].cx, cams[i].cx);
        EXPECT_EQ(back[i].cy, cams[i].cy);
        EXPECT_EQ(back[i].world_to_camera, cams[i].world_to_camera);  // bit-exact doubles
    }
    EXPECT_EQ(CamerasToJson(back), text);
}

TEST(CamerasJson, FileRoundTripAndWireFormat) {
    auto dir = std::filesystem::temp_directory_path() / ("camera_test_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    std::string path = (dir / "cameras.json").string();
    auto cams = OrbitCameras(2, 0, 2, Eigen::Vector3d::Zero(), 90, 4, 2);
    WriteCamerasJson(path, cams);
    auto back = ReadCamerasJson(path);
    ASSERT_EQ(back.size(), 2u);
    EXPECT_EQ(back[1].world_to_camera, cams[1].world_to_camera);
    std::ifstream f(path);
    std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    for (const char* key : {"\"cameras\"", "\"name\": \"0000\"", "\"width\": 4", "\"height\": 2", "\"fx\"",
                            "\"fy\"", "\"cx\": 2.0", "\"cy\": 1.0", "\"world_to_camera\"", "[0, 0, 0, 1]"}) {
        EXPECT_NE(text.find(key), std::string::npos) << key << "\n" << text;
    }
    std::filesystem::remove_all(dir);
    EXPECT_THROW(ReadCamerasJson((dir / "none.json").string()), InputError);
}

TEST(CamerasJson, AcceptsMissingNameIntegralFloatsAndExtraKeys) {
    auto cams = ParseCamerasJson(R"({"cameras": [{"width": 64.0, "height": 32, "fx": 50, "fy": 50, "cx": 32,
        "cy": 16, "world_to_camera": [[1,0,0,0],[0,1,0,0],[0,0,1,3],[0,0,0,1]], "extra": true}],
        "comment": "x"})",
                                 "c.json");
    ASSERT_EQ(cams.size(), 1u);
    EXPECT_EQ(cams[0].name, "0000");
    EXPECT_EQ(cams[0].width, 64);
    EXPECT_EQ(cams[0].translation().z(), 3);
}

// The message of the InputError thrown for `text`.
std::string ErrorOf(const std::string& text) {
    try {
        ParseCamerasJson(text, "cams.json");
    } catch (const InputError& e) {
        EXPECT_EQ(e.file(), "cams.json");
        return e.what();
    }
    return "(no error)";
}

std::string Cam(const std::string& field, const std::string& value) {
    std::string fields[][2] = {
        {"name", "\"a\""}, {"width", "64"},
        {"height", "32"},  {"fx", "50"},
        {"fy", "50"},      {"cx", "32"},
        {"cy", "16"},      {"world_to_camera", "[[1,0,0,0],[0,1,0,0],[0,0,1,3],[0,0,0,1]]"}};
    std::string s = "{";
    for (auto& f : fields) {
        if (f[0] == field && value.empty()) continue;
        if (s.size() > 1) s += ", ";
        s += "\"" + f[0] + "\": " + (f[0] == field ? value : f[1]);
    }
    return s + "}";
}

std::string Two(const std::string& field, const std::string& value) {
    return "{\"cameras\": [" + Cam("", "") + ", " + Cam(field, value) + "]}";
}

TEST(CamerasJson, ValidationNamesTheJsonPath) {
    EXPECT_EQ(ErrorOf(Two("", "")), "(no error)");
    EXPECT_EQ(ErrorOf("{\"camera\": []}"), "cams.json: cameras is missing");
    EXPECT_EQ(ErrorOf("[1, 2]"), "cams.json: must hold a JSON object {\"cameras\": [...]}");
    EXPECT_EQ(ErrorOf("{\"cameras\": {}}"), "cams.json: cameras must be an array");
    EXPECT_EQ(ErrorOf("{\"cameras\": []}"), "cams.json: cameras is empty");
    EXPECT_EQ(ErrorOf("{\"cameras\": [3]}"), "cams.json: cameras[0] must be an object");
    EXPECT_EQ(ErrorOf(Two("fx", "-1")), "cams.json: cameras[1].fx must be a positive finite number");
    EXPECT_EQ(ErrorOf(Two("fy", "0")), "cams.json: cameras[1].fy must be a positive finite number");
    EXPECT_EQ(ErrorOf(Two("fx", "\"50\"")), "cams.json: cameras[1].fx must be a positive finite number");
    EXPECT_EQ(ErrorOf(Two("fy", "")), "cams.json: cameras[1].fy is missing");
    EXPECT_EQ(ErrorOf(Two("cx", "null")), "cams.json: cameras[1].cx must be a number, got null");
    EXPECT_EQ(ErrorOf(Two("cy", "")), "cams.json: cameras[1].cy is missing");
    EXPECT_EQ(ErrorOf(Two("name", "7")), "cams.json: cameras[1].name must be a string");
    EXPECT_EQ(ErrorOf(Two("width", "0")), "cams.json: cameras[1].width must be an integer in [1, 16384]");
    EXPECT_EQ(ErrorOf(Two("width", "16385")), "cams.json: cameras[1].width must be an integer in [1, 16384]");
    EXPECT_EQ(ErrorOf(Two("height", "2.5")), "cams.json: cameras[1].height must be an integer in [1, 16384]");
    EXPECT_EQ(ErrorOf(Two("height", "\"32\"")),
              "cams.json: cameras[1].height must be an integer in [1, 16384]");
    EXPECT_EQ(ErrorOf(Two("world_to_camera", "")), "cams.json: cameras[1].world_to_camera is missing");
    EXPECT_EQ(ErrorOf(Two("world_to_camera", "[[1,0,0,0],[0,1,0,0],[0,0,1,3]]")),
              "cams.json: cameras[1].world_to_camera must be a 4×4 array of rows");
    EXPECT_EQ(ErrorOf(Two("world_to_camera", "[[1,0,0,0],[0,1,0],[0,0,1,3],[0,0,0,1]]")),
              "cams.json: cameras[1].world_to_camera[1] must be an array of 4 numbers");
    EXPECT_EQ(ErrorOf(Two("world_to_camera", "[[1,0,0,0],[0,1,0,0],[0,0,1,\"3\"],[0,0,0,1]]")),
              "cams.json: cameras[1].world_to_camera[2][3] must be a number, got string");
    EXPECT_EQ(ErrorOf(Two("world_to_camera", "[[1,0,0,0],[0,1,0,0],[0,0,1,3],[0,0,1,1]]")),
              "cams.json: cameras[1].world_to_camera[3] must be [0, 0, 0, 1]");
    std::string err = ErrorOf(Two("world_to_camera", "[[1,0,0,0],[0,1.001,0,0],[0,0,1,3],[0,0,0,1]]"));
    EXPECT_EQ(err.rfind("cams.json: cameras[1].world_to_camera rotation is not orthonormal", 0), 0u) << err;
    EXPECT_EQ(ErrorOf(Two("world_to_camera", "[[-1,0,0,0],[0,1,0,0],[0,0,1,3],[0,0,0,1]]")),
              "cams.json: cameras[1].world_to_camera rotation is a reflection (determinant −1)");
    // Within the 1e-4 tolerance is accepted.
    EXPECT_EQ(ErrorOf(Two("world_to_camera", "[[1,0,0,0],[0,1.00002,0,0],[0,0,1,3],[0,0,0,1]]")),
              "(no error)");
    err = ErrorOf("{\"cameras\": [");
    EXPECT_EQ(err.rfind("cams.json: invalid JSON: ", 0), 0u) << err;
    err = ErrorOf("");
    EXPECT_EQ(err.rfind("cams.json: invalid JSON: ", 0), 0u) << err;
}

TEST(CamerasJson, WritingNonFiniteThrows) {
    auto cams = OrbitCameras(1, 0, 2, Eigen::Vector3d::Zero(), 40, 8, 8);
    cams[0].fx = NAN;
    EXPECT_THROW(CamerasToJson(cams), Error);
}

}  // namespace
}  // namespace gh::splat
