#include "view/gsview.h"

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "cli/log.h"
#include "io/error.h"
#include "io/file.h"
#include "io/image.h"
#include "splat/camera.h"
#include "view/osmesa_context.h"
#include "view/x11_capture.h"

namespace gh::view {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double>(b - a).count();
}

bool EndsWithPng(const std::string& path) {
    if (path.size() < 4) return false;
    std::string ext = path.substr(path.size() - 4);
    for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return ext == ".png";
}

void WritePng(const std::string& path, int w, int h, const std::vector<uint8_t>& rgb) {
    std::vector<float> f(rgb.size());
    for (size_t i = 0; i < rgb.size(); ++i) f[i] = rgb[i] / 255.0f;  // EncodeByte(kLinear) gives rgb back
    io::WritePng8(path, w, h, 3, f.data(), io::Transfer::kLinear);
}

// The view state the window's mouse and keys change.
struct ViewState {
    double azimuth, elevation, radius;
    Eigen::Vector3d look_at;
    bool mesh, parts, playing;
};

splat::Camera CameraOf(const ViewState& v, double fov, int w, int h) {
    return splat::OrbitCamera(v.azimuth, v.elevation, v.radius, v.look_at, fov, w, h);
}

// Accumulates per-frame timings for the benchmark and the title bar.
struct TimingSum {
    FrameTiming sum;
    int64_t n = 0;
    void Add(const FrameTiming& t) {
        sum.splat_ms += t.splat_ms;
        sum.upload_ms += t.upload_ms;
        sum.draw_ms += t.draw_ms;
        ++n;
    }
    FrameTiming Mean() const {
        FrameTiming m;
        if (n == 0) return m;
        m.splat_ms = sum.splat_ms / n;
        m.upload_ms = sum.upload_ms / n;
        m.draw_ms = sum.draw_ms / n;
        return m;
    }
};

void PrintBenchmark(const char* path, int64_t n, int w, int h, double seconds, const FrameTiming& m,
                    int64_t gaussians) {
    std::printf(
        "gsview benchmark: %s, cpu-texture draw, %lld frames at %dx%d, %lld Gaussians: %.1f FPS "
        "(%.1f ms/frame: CPU splat %.1f, upload %.1f, GL draw %.1f)\n",
        path, static_cast<long long>(n), w, h, static_cast<long long>(gaussians), n / seconds,
        1000.0 * seconds / n, m.splat_ms, m.upload_ms, m.draw_ms);
    std::fflush(stdout);
}

splat::RenderOptions RenderOptionsOf(const GsviewOptions& o) {
    splat::RenderOptions r;
    r.background = o.background.cast<float>();
    r.depth_outputs = false;  // the colour is all a viewer shows
    return r;
}

MeshOverlay MeshOf(const ViewScene& scene) { return {&scene.mesh_vertices(), &scene.mesh_faces()}; }

// ---- Headless: an OSMesa context, the same frame, glReadPixels, PNG ----

GsviewResult RunHeadless(const GsviewOptions& o, ViewScene& scene, ViewState v) {
    GsviewResult result;
    if (!o.output.empty()) io::AtomicFile(o.output).CheckWritable();
    OsmesaContext ctx(o.width, o.height);
    cli::Verbose(std::string("OSMesa: ") + reinterpret_cast<const char*>(ctx.gl().GetString(GL_RENDERER)) +
                 ", OpenGL " + reinterpret_cast<const char*>(ctx.gl().GetString(GL_VERSION)));
    FrameRenderer renderer(ctx.gl());
    const splat::RenderOptions ropt = RenderOptionsOf(o);
    const MeshOverlay mesh = MeshOf(scene);
    auto draw = [&](const ViewState& s) {
        return renderer.Draw(scene.Gaussians(s.parts), CameraOf(s, o.fov, o.width, o.height), ropt,
                             s.mesh ? &mesh : nullptr);
    };
    if (!o.output.empty()) {
        draw(v);
        WritePng(o.output, o.width, o.height, renderer.ReadRgb(o.width, o.height, 0));
        cli::Info("wrote " + o.output);
        result.frames = 1;
    }
    if (o.benchmark > 0) {
        TimingSum sum;
        const double az0 = v.azimuth;
        const auto t0 = Clock::now();
        for (int i = 0; i < o.benchmark; ++i) {
            v.azimuth = az0 + 360.0 * i / o.benchmark;
            if (v.playing && scene.num_frames() > 1) scene.SetFrame((o.frame + i) % scene.num_frames());
            sum.Add(draw(v));
            ctx.gl().Finish();
        }
        result.seconds = Seconds(t0, Clock::now());
        result.frames = o.benchmark;
        result.mean = sum.Mean();
        PrintBenchmark("headless OSMesa", result.frames, o.width, o.height, result.seconds, result.mean,
                       scene.num_gaussians());
    }
    return result;
}

// ---- The window: GLFW, orbit / pan / zoom, keys ----

std::string& GlfwError() {
    static std::string e;
    return e;
}

struct Window {
    GLFWwindow* handle = nullptr;
    ~Window() {
        if (handle != nullptr) glfwDestroyWindow(handle);
        glfwTerminate();
    }
};

struct Input {
    ViewState* view = nullptr;
    ViewState home;
    const ViewScene* scene = nullptr;
    double fov = 40;
    bool dirty = true;
    int step = 0;  // frames to step (arrow keys)
    int button = -1;
    double x = 0, y = 0;
};

void OnKey(GLFWwindow* w, int key, int, int action, int) {
    if (action != GLFW_PRESS && action != GLFW_REPEAT) return;
    Input& in = *static_cast<Input*>(glfwGetWindowUserPointer(w));
    ViewState& v = *in.view;
    switch (key) {
        case GLFW_KEY_SPACE:
            v.playing = !v.playing;
            break;
        case GLFW_KEY_M:
            if (in.scene->has_mesh()) {
                v.mesh = !v.mesh;
            } else {
                cli::Warn("no body mesh: " + in.scene->mesh_note());
            }
            break;
        case GLFW_KEY_P:
            if (in.scene->has_parts()) {
                v.parts = !v.parts;
            } else {
                cli::Warn("no part colours: the PLY has no 'part' property");
            }
            break;
        case GLFW_KEY_R: {
            const bool mesh = v.mesh, parts = v.parts, playing = v.playing;
            v = in.home;
            v.mesh = mesh, v.parts = parts, v.playing = playing;
            break;
        }
        case GLFW_KEY_RIGHT:
        case GLFW_KEY_LEFT:
            v.playing = false;
            in.step += key == GLFW_KEY_RIGHT ? 1 : -1;
            break;
        case GLFW_KEY_ESCAPE:
        case GLFW_KEY_Q:
            glfwSetWindowShouldClose(w, GLFW_TRUE);
            break;
        default:
            return;
    }
    in.dirty = true;
}

void OnButton(GLFWwindow* w, int button, int action, int) {
    Input& in = *static_cast<Input*>(glfwGetWindowUserPointer(w));
    if (action == GLFW_PRESS) {
        in.button = button;
        glfwGetCursorPos(w, &in.x, &in.y);
    } else if (button == in.button) {
        in.button = -1;
    }
}

void OnCursor(GLFWwindow* w, double x, double y) {
    Input& in = *static_cast<Input*>(glfwGetWindowUserPointer(w));
    const double dx = x - in.x, dy = y - in.y;
    in.x = x, in.y = y;
    if (in.button < 0) return;
    ViewState& v = *in.view;
    if (in.button == GLFW_MOUSE_BUTTON_LEFT) {  // orbit: drag right turns the body to the right
        v.azimuth = std::fmod(v.azimuth - 0.4 * dx, 360.0);
        v.elevation = std::clamp(v.elevation + 0.4 * dy, -89.0, 89.0);
    } else {  // pan: the point under the cursor follows it
        int fw = 1, fh = 1;
        glfwGetFramebufferSize(w, &fw, &fh);
        const splat::Camera cam = CameraOf(v, in.fov, std::max(fw, 1), std::max(fh, 1));
        const double metres_per_pixel = v.radius / cam.fy;
        const Eigen::Matrix3d r = cam.rotation();  // rows: camera right, down, forward in world
        v.look_at -= metres_per_pixel * (r.row(0).transpose() * dx + r.row(1).transpose() * dy);
    }
    in.dirty = true;
}

void OnScroll(GLFWwindow* w, double, double dy) {
    Input& in = *static_cast<Input*>(glfwGetWindowUserPointer(w));
    in.view->radius = std::clamp(in.view->radius * std::pow(0.9, dy), 0.02, 1000.0);
    in.dirty = true;
}

void OnResize(GLFWwindow* w, int, int) { static_cast<Input*>(glfwGetWindowUserPointer(w))->dirty = true; }

GsviewResult RunWindow(const GsviewOptions& o, ViewScene& scene, ViewState v) {
    GsviewResult result;
    if (!o.screenshot.empty()) io::AtomicFile(o.screenshot).CheckWritable();
    glfwSetErrorCallback([](int, const char* message) { GlfwError() = message; });
    if (!glfwInit()) {
        cli::Verbose("GLFW: " + GlfwError());
        throw Error("cannot open a window (no display); use --headless -o view.png");
    }
    Window window;
    glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 2);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 1);
    glfwWindowHint(GLFW_DEPTH_BITS, 24);
    glfwWindowHint(GLFW_DOUBLEBUFFER, GLFW_TRUE);
    const std::string name = std::filesystem::path(o.scene.input).filename().string();
    window.handle = glfwCreateWindow(o.width, o.height, ("gsview " + name).c_str(), nullptr, nullptr);
    if (window.handle == nullptr) {
        throw Error("cannot open a window (" + GlfwError() + "); use --headless -o view.png");
    }
    glfwMakeContextCurrent(window.handle);
    const bool timed = o.benchmark > 0 || o.exit_after > 0;
    glfwSwapInterval(timed ? 0 : 1);
    GlApi gl;
    gl.Load([](const char* f) { return reinterpret_cast<void*>(glfwGetProcAddress(f)); }, "GLFW's OpenGL");
    cli::Verbose(std::string("window OpenGL: ") + reinterpret_cast<const char*>(gl.GetString(GL_RENDERER)) +
                 ", " + reinterpret_cast<const char*>(gl.GetString(GL_VERSION)));

    Input in;
    in.view = &v;
    in.home = v;
    in.scene = &scene;
    in.fov = o.fov;
    glfwSetWindowUserPointer(window.handle, &in);
    glfwSetKeyCallback(window.handle, OnKey);
    glfwSetMouseButtonCallback(window.handle, OnButton);
    glfwSetCursorPosCallback(window.handle, OnCursor);
    glfwSetScrollCallback(window.handle, OnScroll);
    glfwSetFramebufferSizeCallback(window.handle, OnResize);
    if (o.benchmark == 0) {
        cli::Info(
            "left drag: orbit, right/middle drag: pan, scroll: zoom, space: play/pause, M: body mesh, "
            "P: part colours, arrows: step, R: reset view, Q/Esc: quit");
    }

    FrameRenderer renderer(gl);
    const splat::RenderOptions ropt = RenderOptionsOf(o);
    const MeshOverlay mesh = MeshOf(scene);
    const int64_t frames = scene.num_frames();
    double anim_time = static_cast<double>(scene.frame());  // in frames
    TimingSum total, recent;
    auto last = Clock::now(), title_time = last;
    const auto start = last;
    const double az0 = v.azimuth;
    double recent_ms = 0;  // wall time of the recent frames, draw to swap
    // FPS in the title: the rate of the frames drawn lately, from their own draw-to-swap time, so an idle
    // window (which draws only when something changes) still shows what a frame costs.
    auto update_title = [&] {
        if (recent.n == 0 || Seconds(title_time, Clock::now()) < 0.5) return;
        char title[512];
        std::snprintf(
            title, sizeof(title),
            "gsview %s - %lld Gaussians - %.1f FPS (%.1f ms/frame, splat %.1f) - frame %lld/%lld%s%s%s",
            name.c_str(), static_cast<long long>(scene.num_gaussians()), 1000.0 * recent.n / recent_ms,
            recent_ms / recent.n, recent.Mean().splat_ms, static_cast<long long>(scene.frame() + 1),
            static_cast<long long>(frames), v.playing || frames == 1 ? "" : " [paused]",
            v.mesh ? " [mesh]" : "", v.parts ? " [parts]" : "");
        glfwSetWindowTitle(window.handle, title);
        cli::Verbose(title);
        recent = TimingSum();
        recent_ms = 0;
        title_time = Clock::now();
    };
    while (!glfwWindowShouldClose(window.handle)) {
        update_title();
        const bool animate = v.playing && frames > 1;
        if (in.dirty || animate || timed) {
            glfwPollEvents();
        } else {
            glfwWaitEventsTimeout(0.5);
        }
        const auto now = Clock::now();
        const double dt = Seconds(last, now);
        last = now;
        if (in.step != 0) {
            anim_time = static_cast<double>(((scene.frame() + in.step) % frames + frames) % frames);
            in.step = 0;
        } else if (v.playing && frames > 1) {
            anim_time = std::fmod(anim_time + (o.benchmark > 0 ? 1.0 : dt * scene.fps()), double(frames));
        }
        if (frames > 1 && static_cast<int64_t>(anim_time) != scene.frame()) {
            scene.SetFrame(static_cast<int64_t>(anim_time));
            in.dirty = true;
        }
        if (o.benchmark > 0) v.azimuth = az0 + 360.0 * total.n / o.benchmark;
        if (!in.dirty && !timed) continue;
        in.dirty = false;

        int fw = 0, fh = 0;
        glfwGetFramebufferSize(window.handle, &fw, &fh);
        if (fw < 1 || fh < 1) continue;  // minimised
        const auto draw_start = Clock::now();
        const FrameTiming t = renderer.Draw(scene.Gaussians(v.parts), CameraOf(v, o.fov, fw, fh), ropt,
                                            v.mesh ? &mesh : nullptr);
        const bool last_frame = o.exit_after > 0 && total.n + 1 >= o.exit_after;
        std::vector<uint8_t> back;  // the screenshot's fallback: the frame as drawn, before the swap
        if (last_frame && !o.screenshot.empty()) back = renderer.ReadRgb(fw, fh, GL_BACK);
        glfwSwapBuffers(window.handle);
        total.Add(t);
        recent.Add(t);
        recent_ms += 1000.0 * Seconds(draw_start, Clock::now());

        if (o.benchmark > 0 && total.n >= o.benchmark) break;
        if (o.exit_after > 0 && total.n >= o.exit_after) {
            if (!o.screenshot.empty()) {
                // What the window shows on the screen after the swap (X server), else the drawn frame.
                gl.Finish();
                std::vector<uint8_t> shown;
                const bool from_x = CaptureX11Window(window.handle, fw, fh, &shown);
                WritePng(o.screenshot, fw, fh, from_x ? shown : back);
                cli::Info("wrote " + o.screenshot + " (" + std::to_string(fw) + "x" + std::to_string(fh) +
                          (from_x ? ", read back from the X server)" : ", GL back buffer)"));
            }
            break;
        }
    }
    gl.Finish();
    result.frames = total.n;
    result.seconds = Seconds(start, Clock::now());
    result.mean = total.Mean();
    if (o.benchmark > 0) {
        int fw = 0, fh = 0;
        glfwGetFramebufferSize(window.handle, &fw, &fh);
        PrintBenchmark("GLFW window", result.frames, fw, fh, result.seconds, result.mean,
                       scene.num_gaussians());
    }
    return result;
}

}  // namespace

void GsviewOptions::Check() const {
    const SceneOptions& s = scene;
    if (s.input.empty()) throw UsageError("an input PLY is required");
    if ((!s.seq_path.empty()) + (!s.motion_path.empty()) + (!s.pose_path.empty()) > 1) {
        throw UsageError("--seq, --motion and --pose exclude each other");
    }
    if (headless) {
        if (output.empty() && benchmark == 0)
            throw UsageError("--headless needs -o view.png (or --benchmark)");
        if (!screenshot.empty() || exit_after != 0) {
            throw UsageError("--screenshot and --exit-after are for the window; --headless writes -o");
        }
    } else if (!output.empty()) {
        throw UsageError("-o is the --headless output; the window's is --screenshot");
    }
    if (!output.empty() && !EndsWithPng(output)) throw UsageError("-o must name a .png file");
    if (!screenshot.empty() && !EndsWithPng(screenshot))
        throw UsageError("--screenshot must name a .png file");
    if (width < 1 || width > 16384 || height < 1 || height > 16384) {
        throw UsageError("--size / --width / --height must be in [1, 16384]");
    }
    if (!(elevation >= -90 && elevation <= 90)) throw UsageError("--elevation must lie in [-90, 90] degrees");
    if (!std::isfinite(azimuth)) throw UsageError("--azimuth must be a finite number");
    if (!(radius > 0) || !std::isfinite(radius)) throw UsageError("--radius must be a positive number");
    if (!(fov > 0 && fov < 180)) throw UsageError("--fov must lie in (0, 180) degrees");
    if (has_look_at && !look_at.allFinite()) throw UsageError("--look-at must be three finite numbers");
    for (int k = 0; k < 3; ++k) {
        if (!(background[k] >= 0 && background[k] <= 1))
            throw UsageError("--bg must be three numbers in [0, 1]");
    }
    if (frame < 0) throw UsageError("--frame must be >= 0");
    if (benchmark < 0 || exit_after < 0) throw UsageError("--benchmark and --exit-after must be >= 0");
    if (!(s.fps > 0 && s.fps <= 1000)) throw UsageError("--fps must lie in (0, 1000]");
    if (!(s.seconds > 0)) throw UsageError("--seconds must be positive");
}

GsviewResult RunGsview(const GsviewOptions& o) {
    o.Check();
    GsviewOptions opt = o;
    if (!opt.screenshot.empty() && opt.exit_after == 0) opt.exit_after = 2;
    SceneOptions so = o.scene;
    so.want_mesh = so.want_mesh || o.show_mesh || !o.headless;
    ViewScene scene(so);
    if (o.frame >= scene.num_frames()) {
        throw UsageError("--frame " + std::to_string(o.frame) + " is past the last frame (" +
                         std::to_string(scene.num_frames() - 1) + ")");
    }
    // As animate: the look-at is the first frame's centre, so the camera stays put while the body moves.
    const Eigen::Vector3d first_centre = scene.BoxCentre();
    scene.SetFrame(o.frame);
    if (o.show_mesh && !scene.has_mesh()) cli::Warn("no body mesh: " + scene.mesh_note());
    if (o.part_colours && !scene.has_parts()) cli::Warn("no part colours: the PLY has no 'part' property");

    ViewState v;
    v.azimuth = o.azimuth;
    v.elevation = o.elevation;
    v.radius = o.radius;
    v.look_at = o.has_look_at ? o.look_at : first_centre;
    v.mesh = o.show_mesh && scene.has_mesh();
    v.parts = o.part_colours && scene.has_parts();
    v.playing = !o.paused;
    char buf[200];
    std::snprintf(buf, sizeof(buf),
                  "%lld frame(s) at %g fps; look-at %.4g %.4g %.4g, radius %g, elevation %g",
                  static_cast<long long>(scene.num_frames()), scene.fps(), v.look_at.x(), v.look_at.y(),
                  v.look_at.z(), v.radius, v.elevation);
    cli::Verbose(buf);
    return o.headless ? RunHeadless(opt, scene, v) : RunWindow(opt, scene, v);
}

}  // namespace gh::view
