// Dense double-precision reference for the splat rasteriser, written from the math (3DGS Eqs. 2–6, EWA,
// Mip-Splatting Eq. 10) and docs/splat.md rather than from the kernel: every Gaussian against every pixel, no
// tiles, the same near plane, 3σ box (radius as documented, INRIA's λ_max floor included), alpha and
// early-stop rules, the same depth order (stable, ties by index).
// Real SH come from associated Legendre functions, not from the Cartesian polynomials in lib/splat/sh.cpp.
#pragma once

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <random>
#include <vector>

#include "splat/camera.h"
#include "splat/rasterize.h"

namespace gh::splat::testing {

// Gaussians in double, the same layout as GaussianView.
struct Scene {
    int sh_degree = 0;
    std::vector<double> means, log_scales, quats, opacities, sh;
    int64_t size() const { return static_cast<int64_t>(opacities.size()); }
    int num_sh() const { return (sh_degree + 1) * (sh_degree + 1); }
};

struct FloatScene {
    int sh_degree = 0;
    std::vector<float> means, log_scales, quats, opacities, sh;
    GaussianView view() const {
        GaussianView v;
        v.count = static_cast<int64_t>(opacities.size());
        v.sh_degree = sh_degree;
        v.means = means.data();
        v.log_scales = log_scales.data();
        v.quats = quats.data();
        v.opacities = opacities.data();
        v.sh = sh.data();
        return v;
    }
};

inline FloatScene ToFloat(const Scene& s) {
    auto cast = [](const std::vector<double>& v) { return std::vector<float>(v.begin(), v.end()); };
    FloatScene f;
    f.sh_degree = s.sh_degree;
    f.means = cast(s.means);
    f.log_scales = cast(s.log_scales);
    f.quats = cast(s.quats);
    f.opacities = cast(s.opacities);
    f.sh = cast(s.sh);
    return f;
}

// Real spherical harmonic Y_l^m (Condon–Shortley phase, orthonormal on the sphere) at a unit direction.
inline double RealSh(int l, int m, const Eigen::Vector3d& d) {
    const double theta = std::acos(std::clamp(d.z(), -1.0, 1.0));
    const double phi = std::atan2(d.y(), d.x());
    const int am = std::abs(m);
    double fact = 1.0;  // (l − |m|)! / (l + |m|)!
    for (int k = l - am + 1; k <= l + am; ++k) fact /= k;
    const double norm = std::sqrt((2 * l + 1) / (4 * M_PI) * fact);
    // std::assoc_legendre omits the Condon–Shortley phase (−1)^m.
    const double legendre = ((am % 2) ? -1.0 : 1.0) * std::assoc_legendre(l, am, std::cos(theta));
    if (m == 0) return norm * legendre;
    if (m > 0) return std::sqrt(2.0) * norm * std::cos(m * phi) * legendre;
    return std::sqrt(2.0) * norm * std::sin(am * phi) * legendre;
}

struct ReferenceImages {
    std::vector<double> rgb, alpha, depth, depth_expected;
    int64_t num_invalid = 0;
};

// What happened to each (Gaussian, pixel) pair.
enum class Fate : uint8_t {
    kOutside,  // not in the Gaussian's box (or the Gaussian is culled or invalid)
    kCut,      // in the box, α < 1/255: skipped
    kUsed,     // composited with α = raw α ≤ 0.99
    kClamped,  // composited with α = 0.99 < raw α
    kStopper,  // T(1 − α) < 1e-4: the pixel stopped here, this pair not composited
    kBehind,   // in the box, after the pixel's early stop
};

// The fate of every pair and how far the scene sits from each discontinuity of the renderer, over the pairs
// where that threshold decides something, so a finite-difference test can show that its steps cross none.
// Log distances are relative (|ln(x / threshold)|), box distances in pixels.
struct ReferenceTrace {
    int64_t pixels = 0;
    std::vector<Fate> fate;  // [gaussian · pixels + pixel]
    // |ln(255 α)|, α after the clamp, over the pairs in a box before the stop; |ln(raw α / 0.99)| over the
    // same pairs; |ln(T (1 − α) / 1e-4)| over the pairs that pass the cut.
    double cut = INFINITY, clamp = INFINITY, stop = INFINITY;
    // Pixels: | |dx| − r | and | |dy| − r | over the pairs within r + 1 with α ≥ 1/255, and 3√λ_max (r before
    // its ceil) to the nearest integer over those pairs' Gaussians.
    double box = INFINITY, radius = INFINITY;
    double colour = INFINITY;  // |SH + 0.5| over the channels of the projected Gaussians
    Fate At(int64_t gaussian, int64_t pixel) const { return fate[gaussian * pixels + pixel]; }
    int64_t Count(Fate f) const { return std::count(fate.begin(), fate.end(), f); }
};

inline ReferenceImages RenderReference(const Scene& scene, const Camera& cam, const RenderOptions& opt,
                                       ReferenceTrace* trace = nullptr) {
    const int w = cam.width, h = cam.height;
    const int degree = opt.sh_degree < 0 ? scene.sh_degree : std::min(opt.sh_degree, scene.sh_degree);
    const Eigen::Matrix3d rc = cam.rotation();
    const Eigen::Vector3d tc = cam.translation();
    const Eigen::Vector3d center = cam.center();
    const double lim_x = 1.3 * w / (2 * cam.fx), lim_y = 1.3 * h / (2 * cam.fy);
    struct G {
        double u, v, z, radius, radius_raw, opacity;
        Eigen::Matrix2d conic;
        Eigen::Vector3d color;
        int64_t index;
    };
    std::vector<G> list;
    ReferenceImages out;
    const int k_stored = scene.num_sh();
    for (int64_t i = 0; i < scene.size(); ++i) {
        bool finite = std::isfinite(scene.opacities[i]);
        for (int k = 0; k < 3; ++k) finite = finite && std::isfinite(scene.means[i * 3 + k]);
        for (int k = 0; k < 3; ++k) finite = finite && std::isfinite(scene.log_scales[i * 3 + k]);
        for (int k = 0; k < 4; ++k) finite = finite && std::isfinite(scene.quats[i * 4 + k]);
        for (int k = 0; k < (degree + 1) * (degree + 1) * 3; ++k) {
            finite = finite && std::isfinite(scene.sh[i * k_stored * 3 + k]);
        }
        if (!finite) {
            ++out.num_invalid;
            continue;
        }
        const Eigen::Vector3d mean(scene.means[i * 3], scene.means[i * 3 + 1], scene.means[i * 3 + 2]);
        const Eigen::Vector3d p = rc * mean + tc;
        if (!(p.z() > opt.near_plane)) continue;
        Eigen::Quaterniond q(scene.quats[i * 4], scene.quats[i * 4 + 1], scene.quats[i * 4 + 2],
                             scene.quats[i * 4 + 3]);
        if (q.norm() < 1e-10) {
            ++out.num_invalid;
            continue;
        }
        q.normalize();
        const Eigen::Vector3d s(std::exp(scene.log_scales[i * 3]), std::exp(scene.log_scales[i * 3 + 1]),
                                std::exp(scene.log_scales[i * 3 + 2]));
        const Eigen::Matrix3d rs = q.toRotationMatrix() * s.asDiagonal();
        const Eigen::Matrix3d sigma = rs * rs.transpose();
        const double tx = std::clamp(p.x() / p.z(), -lim_x, lim_x) * p.z();
        const double ty = std::clamp(p.y() / p.z(), -lim_y, lim_y) * p.z();
        Eigen::Matrix<double, 2, 3> jac;
        jac << cam.fx / p.z(), 0, -cam.fx * tx / (p.z() * p.z()), 0, cam.fy / p.z(),
            -cam.fy * ty / (p.z() * p.z());
        const Eigen::Matrix2d cov = jac * rc * sigma * rc.transpose() * jac.transpose();
        const Eigen::Matrix2d dilated = cov + 0.3 * Eigen::Matrix2d::Identity();
        double rho = 1;
        if (opt.antialiased)
            rho = std::sqrt(std::max(0.005 * 0.005, cov.determinant() / dilated.determinant()));
        G g;
        g.index = i;
        g.u = cam.fx * p.x() / p.z() + cam.cx;
        g.v = cam.fy * p.y() / p.z() + cam.cy;
        g.z = p.z();
        g.conic = dilated.inverse();
        // λ_max of the dilated covariance with the documented floor: m + √max(0.1, m² − det), m the mean of
        // the diagonal (the floor widens nearly isotropic Gaussians' boxes, as in INRIA's rasteriser).
        const double mid = 0.5 * (dilated(0, 0) + dilated(1, 1));
        const double lambda_max = mid + std::sqrt(std::max(0.1, mid * mid - dilated.determinant()));
        g.radius_raw = 3 * std::sqrt(lambda_max);
        g.radius = std::ceil(g.radius_raw);
        g.opacity = rho / (1 + std::exp(-scene.opacities[i]));
        const Eigen::Vector3d dir = (mean - center).normalized();
        for (int c = 0; c < 3; ++c) {
            double sum = 0;
            for (int l = 0; l <= degree; ++l) {
                for (int m = -l; m <= l; ++m)
                    sum += RealSh(l, m, dir) * scene.sh[(i * k_stored + l * l + l + m) * 3 + c];
            }
            g.color[c] = std::max(sum + 0.5, 0.0);
            if (trace) trace->colour = std::min(trace->colour, std::abs(sum + 0.5));
        }
        list.push_back(g);
    }
    std::stable_sort(list.begin(), list.end(), [](const G& a, const G& b) { return a.z < b.z; });
    if (trace) {
        trace->pixels = static_cast<int64_t>(w) * h;
        trace->fate.assign(static_cast<size_t>(scene.size() * trace->pixels), Fate::kOutside);
    }
    auto set_fate = [&](const G& g, size_t p, Fate f) {
        if (trace) trace->fate[static_cast<size_t>(g.index * trace->pixels) + p] = f;
    };
    out.rgb.assign(static_cast<size_t>(w) * h * 3, 0);
    out.alpha.assign(static_cast<size_t>(w) * h, 0);
    out.depth.assign(static_cast<size_t>(w) * h, 0);
    out.depth_expected.assign(static_cast<size_t>(w) * h, 0);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            const Eigen::Vector2d pix(x + 0.5, y + 0.5);
            const size_t p = static_cast<size_t>(y) * w + x;
            double t = 1, d = 0, wsum = 0;
            Eigen::Vector3d color = Eigen::Vector3d::Zero();
            bool stopped = false;
            for (const G& g : list) {
                const Eigen::Vector2d delta = pix - Eigen::Vector2d(g.u, g.v);
                const double ax = std::abs(delta.x()), ay = std::abs(delta.y());
                const bool in_box = ax <= g.radius && ay <= g.radius;
                if (stopped) {
                    if (in_box) set_fate(g, p, Fate::kBehind);
                    continue;
                }
                const double power = -0.5 * delta.dot(g.conic * delta);
                const double raw_alpha = g.opacity * std::exp(power);
                const double alpha = std::min(0.99, raw_alpha);
                if (trace && ax <= g.radius + 1 && ay <= g.radius + 1 && alpha >= 1.0 / 255.0) {
                    trace->box = std::min({trace->box, std::abs(ax - g.radius), std::abs(ay - g.radius)});
                    trace->radius =
                        std::min(trace->radius, std::abs(g.radius_raw - std::round(g.radius_raw)));
                }
                if (!in_box) continue;
                if (power > 0) continue;
                if (trace) {
                    trace->cut = std::min(trace->cut, std::abs(std::log(255.0 * alpha)));
                    trace->clamp = std::min(trace->clamp, std::abs(std::log(raw_alpha / 0.99)));
                }
                if (alpha < 1.0 / 255.0) {
                    set_fate(g, p, Fate::kCut);
                    continue;
                }
                if (trace) trace->stop = std::min(trace->stop, std::abs(std::log(t * (1 - alpha) / 1e-4)));
                if (t * (1 - alpha) < 1e-4) {
                    set_fate(g, p, Fate::kStopper);
                    if (!trace) break;
                    stopped = true;  // go on only to mark the pairs behind
                    continue;
                }
                set_fate(g, p, raw_alpha > 0.99 ? Fate::kClamped : Fate::kUsed);
                color += alpha * t * g.color;
                d += alpha * t * g.z;
                wsum += alpha * t;
                t *= 1 - alpha;
            }
            for (int c = 0; c < 3; ++c) out.rgb[p * 3 + c] = color[c] + t * opt.background[c];
            out.alpha[p] = 1 - t;
            out.depth[p] = d;
            out.depth_expected[p] = wsum > 0 ? d / wsum : 0;
        }
    }
    return out;
}

// A pinhole camera looking along +z of a slightly rotated frame; fx = fy = focal_scale·width.
inline Camera MakeCamera(int width, int height, double focal_scale, uint64_t seed) {
    Camera cam;
    cam.width = width;
    cam.height = height;
    cam.fx = cam.fy = focal_scale * width;
    cam.cx = width / 2.0;
    cam.cy = height / 2.0;
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> n(0, 0.15);
    const Eigen::Matrix3d r = Eigen::AngleAxisd(n(rng), Eigen::Vector3d::UnitX()).toRotationMatrix() *
                              Eigen::AngleAxisd(n(rng), Eigen::Vector3d::UnitY()).toRotationMatrix() *
                              Eigen::AngleAxisd(n(rng), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    cam.world_to_camera.setIdentity();
    cam.world_to_camera.topLeftCorner<3, 3>() = r;
    cam.world_to_camera.topRightCorner<3, 1>() = Eigen::Vector3d(n(rng), n(rng), n(rng));
    return cam;
}

struct SceneParams {
    double min_opacity = 0.05, max_opacity = 0.9;
    double min_scale = 0.03, max_scale = 0.2;  // world units (depths 2–5)
    double margin = 0.1;                       // means up to this fraction of the image outside it
};

// n Gaussians in front of `cam` (depth 2–5), means spread over the image and a margin around it.
inline Scene MakeSyntheticSplats(int n, int sh_degree, uint64_t seed, const Camera& cam,
                                 const SceneParams& params = {}) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> uni(0, 1);
    std::normal_distribution<double> normal(0, 1);
    Scene s;
    s.sh_degree = sh_degree;
    const int k = s.num_sh();
    const Eigen::Matrix3d r = cam.rotation();
    const Eigen::Vector3d t = cam.translation();
    for (int i = 0; i < n; ++i) {
        const double z = 2 + 3 * uni(rng);
        const double u = (-params.margin + (1 + 2 * params.margin) * uni(rng)) * cam.width;
        const double v = (-params.margin + (1 + 2 * params.margin) * uni(rng)) * cam.height;
        const Eigen::Vector3d p((u - cam.cx) / cam.fx * z, (v - cam.cy) / cam.fy * z, z);
        const Eigen::Vector3d m = r.transpose() * (p - t);
        for (int c = 0; c < 3; ++c) s.means.push_back(m[c]);
        for (int c = 0; c < 3; ++c) {
            s.log_scales.push_back(
                std::log(params.min_scale + (params.max_scale - params.min_scale) * uni(rng)));
        }
        for (int c = 0; c < 4; ++c) s.quats.push_back(normal(rng));
        const double o = params.min_opacity + (params.max_opacity - params.min_opacity) * uni(rng);
        s.opacities.push_back(std::log(o / (1 - o)));
        for (int j = 0; j < k; ++j) {
            for (int c = 0; c < 3; ++c) s.sh.push_back((j == 0 ? 0.8 : 0.25) * normal(rng));
        }
    }
    return s;
}

}  // namespace gh::splat::testing
