// CPU Gaussian-splat rasteriser (3DGS, Kerbl et al. 2023, Eqs. 2–6 for the projection and compositing; EWA
// splatting, Zwicker et al. 2002, for the local affine approximation; Mip-Splatting, Yu et al. 2024, Eq. 10
// for the antialiased opacity compensation). Constants as INRIA / gsplat (DESIGN.md §4).
//
// Pipeline: preprocess (parallel over Gaussians) → radix sort of visible Gaussians by depth → counting-sort
// binning into 16×16 tiles (tile-major, depth order inside a tile) → per-tile compositing (parallel over
// tiles), each Gaussian evaluated only over its 3σ box ∩ tile in 8-pixel chunks written for the vectoriser.
// Backward: per tile back to front, per (tile, Gaussian) pair partial sums written to that pair's own slot,
// then reduced per Gaussian in tile order, so gradients are bit-identical for any thread count.
#include "splat/rasterize.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>

#include "splat/rasterize_internal.h"
#include "splat/sh.h"

namespace gh::splat {

using internal::GaussiansT;
using internal::GradImagesT;
using internal::GradsT;
using internal::ImagesT;
using internal::kLanes;
using internal::kTileSize;
using internal::Splat;
using internal::StateT;

RenderState::RenderState() : impl_(std::make_unique<Impl>()) {}
RenderState::~RenderState() = default;
RenderState::RenderState(RenderState&&) noexcept = default;
RenderState& RenderState::operator=(RenderState&&) noexcept = default;

GaussianView ViewOf(const io::GaussianCloud& cloud) {
    GaussianView view;
    view.count = cloud.size();
    view.sh_degree = cloud.sh_degree;
    view.means = cloud.means.data();
    view.log_scales = cloud.log_scales.data();
    view.quats = cloud.quats.data();
    view.opacities = cloud.opacities.data();
    view.sh = cloud.sh.data();
    return view;
}

void GaussianGradients::Resize(int64_t count, int sh_degree) {
    const size_t n = static_cast<size_t>(std::max<int64_t>(count, 0));
    const size_t k = static_cast<size_t>(NumShCoeffs(sh_degree));
    means.assign(n * 3, 0.f);
    log_scales.assign(n * 3, 0.f);
    quats.assign(n * 4, 0.f);
    opacities.assign(n, 0.f);
    sh.assign(n * k * 3, 0.f);
}

namespace {

constexpr double kLowPass = 0.3;            // added to the 2D covariance diagonal
constexpr double kMinAlpha = 1.0 / 255.0;   // contributions below are skipped
constexpr double kMaxAlpha = 0.99;
constexpr double kMinTransmittance = 1e-4;  // early stop
constexpr double kFovClamp = 1.3;           // Jacobian evaluated at |x/z| ≤ 1.3·tan(fov/2)
constexpr double kMinCompensation = 0.005;  // antialiased ρ lower bound

// exp for x ≤ 0, vectorisable (no libm call): Cody–Waite reduction by ln 2 and a degree-7 polynomial (Cephes
// expf coefficients); relative error ≈ 1e-7 on [−87, 0], the range compositing needs.
inline float ExpNonPositive(float x) {
    x = x < -87.f ? -87.f : x;
    x = x < 0.f ? x : 0.f;
    const float magic = 12582912.f;  // 1.5·2²³: adding and subtracting rounds to the nearest integer
    const float n = (x * 1.44269504088896341f + magic) - magic;
    float r = x - n * 0.693359375f;
    r = r - n * -2.12194440e-4f;
    float p = 1.9875691500e-4f;
    p = p * r + 1.3981999507e-3f;
    p = p * r + 8.3334519073e-3f;
    p = p * r + 4.1665795894e-2f;
    p = p * r + 1.6666665459e-1f;
    p = p * r + 5.0000001201e-1f;
    p = p * r * r + r + 1.f;
    const int32_t bits = (static_cast<int32_t>(n) + 127) << 23;
    float scale;
    std::memcpy(&scale, &bits, sizeof(scale));
    return p * scale;
}
inline double ExpNonPositive(double x) { return std::exp(x > 0.0 ? 0.0 : x); }

template <typename S>
inline bool AllFinite(const S* values, int count) {
    for (int i = 0; i < count; ++i) {
        if (!std::isfinite(values[i])) return false;
    }
    return true;
}

template <typename S>
struct CameraS {
    S rot[9];  // world-to-camera rotation, row-major
    S trans[3];
    S center[3];
    S fx, fy, cx, cy;
    S lim_x, lim_y;  // clamp of x/z and y/z for the Jacobian
    int width, height;
};

template <typename S>
CameraS<S> ConvertCamera(const Camera& camera) {
    CameraS<S> cam;
    const Eigen::Matrix3d rot = camera.rotation();
    const Eigen::Vector3d trans = camera.translation();
    const Eigen::Vector3d center = camera.center();
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) cam.rot[r * 3 + c] = static_cast<S>(rot(r, c));
        cam.trans[r] = static_cast<S>(trans(r));
        cam.center[r] = static_cast<S>(center(r));
    }
    cam.fx = static_cast<S>(camera.fx);
    cam.fy = static_cast<S>(camera.fy);
    cam.cx = static_cast<S>(camera.cx);
    cam.cy = static_cast<S>(camera.cy);
    // tan(fov/2) = W / (2 fx): computed here rather than through Camera::fov_x (camera.cpp).
    cam.lim_x = static_cast<S>(kFovClamp * camera.width / (2.0 * camera.fx));
    cam.lim_y = static_cast<S>(kFovClamp * camera.height / (2.0 * camera.fy));
    cam.width = camera.width;
    cam.height = camera.height;
    return cam;
}

// Every intermediate of one Gaussian's preprocessing; the backward pass recomputes it with the same code.
template <typename S>
struct Projection {
    S p[3];           // view-space mean
    S qn[4];          // normalised quaternion
    S qnorm;
    S scale[3];
    S rq[9];          // R(q)
    S mq[9];          // R(q)·diag(s)
    S cov3[9];        // world-space 3D covariance
    S rx, ry;         // clamped x/z, y/z
    bool clamp_x, clamp_y;
    S jw[6];          // J·W (2×3), W the camera rotation
    S cov2[3];        // 2D covariance before the low-pass (A, B, C)
    S det_dilated;
    S ratio;          // det Σ / det(Σ + 0.3 I)
    bool rho_clamped;
    S rho;
    S opacity;        // sigmoid(logit)
    S dir[3];         // unit view direction (camera centre → mean)
    S dir_len;
    S sh_out[3];      // SH before the +0.5 and clamp
};

// Returns kVisible / kCulled / kInvalid; fills `proj` and `splat` as far as it got.
// `tight_box` = false (the backward pass, which needs only the projection) keeps the square 3σ box: a superset
// of the tight one, so a Gaussian visible in the forward pass stays visible.
template <typename S>
uint8_t Project(const GaussiansT<S>& g, int64_t i, const CameraS<S>& cam, int degree, bool antialiased,
                S near_plane, Projection<S>* proj, Splat<S>* splat, bool tight_box = true) {
    Projection<S>& w = *proj;
    const int k_stored = NumShCoeffs(g.sh_degree);
    const S* mean = g.means + i * 3;
    const S* log_scale = g.log_scales + i * 3;
    const S* quat = g.quats + i * 4;
    const S* coeffs = g.sh + i * k_stored * 3;
    if (!AllFinite(mean, 3) || !AllFinite(log_scale, 3) || !AllFinite(quat, 4) ||
        !std::isfinite(g.opacities[i]) || !AllFinite(coeffs, NumShCoeffs(degree) * 3)) {
        return internal::kInvalid;
    }
    for (int r = 0; r < 3; ++r) {
        w.p[r] = cam.rot[r * 3 + 0] * mean[0] + cam.rot[r * 3 + 1] * mean[1] + cam.rot[r * 3 + 2] * mean[2] +
                 cam.trans[r];
    }
    if (!AllFinite(w.p, 3)) return internal::kInvalid;
    if (!(w.p[2] > near_plane)) return internal::kCulled;

    // Σ = R S Sᵀ Rᵀ (3DGS Eq. 6).
    const S qq = quat[0] * quat[0] + quat[1] * quat[1] + quat[2] * quat[2] + quat[3] * quat[3];
    if (!(qq > S(1e-20)) || !std::isfinite(qq)) return internal::kInvalid;
    w.qnorm = std::sqrt(qq);
    for (int k = 0; k < 4; ++k) w.qn[k] = quat[k] / w.qnorm;
    const S qw = w.qn[0], qx = w.qn[1], qy = w.qn[2], qz = w.qn[3];
    S* rq = w.rq;
    rq[0] = 1 - 2 * (qy * qy + qz * qz);
    rq[1] = 2 * (qx * qy - qw * qz);
    rq[2] = 2 * (qx * qz + qw * qy);
    rq[3] = 2 * (qx * qy + qw * qz);
    rq[4] = 1 - 2 * (qx * qx + qz * qz);
    rq[5] = 2 * (qy * qz - qw * qx);
    rq[6] = 2 * (qx * qz - qw * qy);
    rq[7] = 2 * (qy * qz + qw * qx);
    rq[8] = 1 - 2 * (qx * qx + qy * qy);
    for (int k = 0; k < 3; ++k) w.scale[k] = std::exp(log_scale[k]);
    if (!AllFinite(w.scale, 3)) return internal::kInvalid;
    for (int r = 0; r < 3; ++r) {
        for (int k = 0; k < 3; ++k) w.mq[r * 3 + k] = rq[r * 3 + k] * w.scale[k];
    }
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            w.cov3[r * 3 + c] = w.mq[r * 3 + 0] * w.mq[c * 3 + 0] + w.mq[r * 3 + 1] * w.mq[c * 3 + 1] +
                                w.mq[r * 3 + 2] * w.mq[c * 3 + 2];
        }
    }

    // EWA: Σ' = J W Σ Wᵀ Jᵀ with J at the clamped point (3DGS Eq. 5).
    const S z = w.p[2];
    const S inv_z = S(1) / z;
    const S rx = w.p[0] * inv_z, ry = w.p[1] * inv_z;
    w.clamp_x = std::abs(rx) > cam.lim_x;
    w.clamp_y = std::abs(ry) > cam.lim_y;
    w.rx = std::min(cam.lim_x, std::max(-cam.lim_x, rx));
    w.ry = std::min(cam.lim_y, std::max(-cam.lim_y, ry));
    const S j00 = cam.fx * inv_z, j02 = -cam.fx * w.rx * inv_z;
    const S j11 = cam.fy * inv_z, j12 = -cam.fy * w.ry * inv_z;
    for (int c = 0; c < 3; ++c) {
        w.jw[c] = j00 * cam.rot[c] + j02 * cam.rot[6 + c];
        w.jw[3 + c] = j11 * cam.rot[3 + c] + j12 * cam.rot[6 + c];
    }
    S t[6];  // (J W) Σ, 2×3
    for (int r = 0; r < 2; ++r) {
        for (int c = 0; c < 3; ++c) {
            t[r * 3 + c] = w.jw[r * 3 + 0] * w.cov3[c] + w.jw[r * 3 + 1] * w.cov3[3 + c] +
                           w.jw[r * 3 + 2] * w.cov3[6 + c];
        }
    }
    w.cov2[0] = t[0] * w.jw[0] + t[1] * w.jw[1] + t[2] * w.jw[2];
    w.cov2[1] = t[0] * w.jw[3] + t[1] * w.jw[4] + t[2] * w.jw[5];
    w.cov2[2] = t[3] * w.jw[3] + t[4] * w.jw[4] + t[5] * w.jw[5];
    const S ad = w.cov2[0] + S(kLowPass), bd = w.cov2[1], cd = w.cov2[2] + S(kLowPass);
    w.det_dilated = ad * cd - bd * bd;
    if (!AllFinite(w.cov2, 3) || !std::isfinite(w.det_dilated) || !(w.det_dilated > 0)) {
        return internal::kInvalid;
    }
    w.rho = 1;
    w.rho_clamped = true;
    w.ratio = 1;
    if (antialiased) {
        // Mip-Splatting Eq. 10: ρ = √(det Σ / det(Σ + 0.3 I)), bounded below.
        const S det = w.cov2[0] * w.cov2[2] - w.cov2[1] * w.cov2[1];
        w.ratio = det / w.det_dilated;
        const S min_ratio = S(kMinCompensation * kMinCompensation);
        w.rho_clamped = !(w.ratio > min_ratio);
        w.rho = std::sqrt(w.rho_clamped ? min_ratio : w.ratio);
    }
    const S inv_det = S(1) / w.det_dilated;
    Splat<S>& s = *splat;
    s.a = cd * inv_det;
    s.b = -bd * inv_det;
    s.c = ad * inv_det;
    s.u = cam.fx * w.p[0] * inv_z + cam.cx;
    s.v = cam.fy * w.p[1] * inv_z + cam.cy;
    s.depth = z;
    const S mid = S(0.5) * (ad + cd);
    const S lambda = mid + std::sqrt(std::max(S(0.1), mid * mid - w.det_dilated));
    const S radius = std::ceil(S(3) * std::sqrt(lambda));
    if (!std::isfinite(s.u) || !std::isfinite(s.v) || !std::isfinite(radius) || !std::isfinite(s.a) ||
        !std::isfinite(s.b) || !std::isfinite(s.c)) {
        return internal::kInvalid;
    }
    w.opacity = S(1) / (S(1) + std::exp(-g.opacities[i]));
    s.opacity = w.opacity * w.rho;
    if (!(s.opacity >= S(kMinAlpha))) return internal::kCulled;

    // Where α = o·exp(power) ≥ 1/255 at all: q = dᵀ K d ≤ 2 ln(255 o), K the conic. s.r2 is that bound with
    // a margin that covers the float rounding of the tile kernels' power, exp and α (so no pixel the kernels
    // would keep is ever skipped); the box and the per-row ranges of the kernels are cut to that ellipse.
    const double ka = static_cast<double>(s.a), kb = static_cast<double>(s.b), kc = static_cast<double>(s.c);
    const double kdet = ka * kc - kb * kb;
    S half_x = radius, half_y = radius;
    s.r2 = std::numeric_limits<S>::infinity();
    if (tight_box && kdet > 0 && ka > 0 && kc > 0) {
        const double sxx = kc / kdet, syy = ka / kdet;  // the (float) conic's inverse
        const double cond = ka * sxx + kc * syy + 2 * std::abs(kb) * std::sqrt(sxx * syy);
        // (ln in S: its rounding, ~1e-7, is far inside the margin)
        const double r2 = 2 * static_cast<double>(std::log(std::max(S(255) * s.opacity, S(1))));
        const double r2m = r2 * (1 + 1e-5 * cond) + 1e-4;
        if (std::isfinite(r2m)) {
            s.r2 = static_cast<S>(r2m);
            // (+1e-5 relative, 1e-3 px: covers the rounding of the box bounds below, u ± half, in S)
            half_x = static_cast<S>(std::min(static_cast<double>(radius), std::sqrt(r2m * sxx) * (1 + 1e-5) + 1e-3));
            half_y = static_cast<S>(std::min(static_cast<double>(radius), std::sqrt(r2m * syy) * (1 + 1e-5) + 1e-3));
        }
    }
    // Pixel i is inside when |i + 0.5 − u| ≤ r. Clip in floating point before converting, so a huge radius
    // or a far-off mean cannot overflow the integers (INRIA #781).
    const S fx0 = std::ceil(s.u - half_x - S(0.5)), fx1 = std::floor(s.u + half_x - S(0.5));
    const S fy0 = std::ceil(s.v - half_y - S(0.5)), fy1 = std::floor(s.v + half_y - S(0.5));
    if (fx1 < 0 || fy1 < 0 || fx0 > S(cam.width - 1) || fy0 > S(cam.height - 1) || fx0 > fx1 || fy0 > fy1) {
        return internal::kCulled;
    }
    s.box[0] = static_cast<int32_t>(std::max(fx0, S(0)));
    s.box[1] = static_cast<int32_t>(std::max(fy0, S(0)));
    s.box[2] = static_cast<int32_t>(std::min(fx1, S(cam.width - 1)));
    s.box[3] = static_cast<int32_t>(std::min(fy1, S(cam.height - 1)));

    // View-dependent colour: direction from the camera centre to the mean.
    for (int k = 0; k < 3; ++k) w.dir[k] = mean[k] - cam.center[k];
    w.dir_len = std::sqrt(w.dir[0] * w.dir[0] + w.dir[1] * w.dir[1] + w.dir[2] * w.dir[2]);
    for (int k = 0; k < 3; ++k) w.dir[k] /= w.dir_len;
    EvalSh<S>(degree, coeffs, w.dir, w.sh_out);
    for (int c = 0; c < 3; ++c) s.color[c] = std::max(w.sh_out[c] + S(0.5), S(0));
    return internal::kVisible;
}

// Stable LSD radix sort of 32-bit keys carrying 32-bit values (11-bit digits, three passes).
void RadixSort(std::vector<uint32_t>* keys, std::vector<int32_t>* values) {
    const size_t n = keys->size();
    std::vector<uint32_t> keys_tmp(n);
    std::vector<int32_t> values_tmp(n);
    constexpr int kBits = 11, kBuckets = 1 << kBits;
    std::vector<size_t> count(kBuckets);
    for (int shift = 0; shift < 32; shift += kBits) {
        std::fill(count.begin(), count.end(), 0);
        for (size_t i = 0; i < n; ++i) ++count[((*keys)[i] >> shift) & (kBuckets - 1)];
        size_t run = 0;
        for (auto& c : count) {
            const size_t here = c;
            c = run;
            run += here;
        }
        for (size_t i = 0; i < n; ++i) {
            const size_t dst = count[((*keys)[i] >> shift) & (kBuckets - 1)]++;
            keys_tmp[dst] = (*keys)[i];
            values_tmp[dst] = (*values)[i];
        }
        keys->swap(keys_tmp);
        values->swap(values_tmp);
    }
}

// Sort key of a positive depth: the bits of a positive float order like the float (doubles are rounded to
// float, ties then go by index, as everywhere else).
inline uint32_t DepthKey(double depth) {
    const float f = static_cast<float>(depth);
    uint32_t bits;
    std::memcpy(&bits, &f, sizeof(bits));
    return bits;
}

template <typename S>
void Preprocess(const GaussiansT<S>& g, const CameraS<S>& cam, const RenderOptions& options, int degree,
                StateT<S>* st) {
    const int64_t n = g.count;
    st->status.assign(static_cast<size_t>(n), internal::kCulled);
    st->splats.resize(static_cast<size_t>(n));
    const S near_plane = static_cast<S>(options.near_plane);
    tbb::parallel_for(tbb::blocked_range<int64_t>(0, n, 1024), [&](const tbb::blocked_range<int64_t>& range) {
        Projection<S> proj;
        for (int64_t i = range.begin(); i < range.end(); ++i) {
            st->status[i] = Project<S>(g, i, cam, degree, options.antialiased, near_plane, &proj, &st->splats[i]);
        }
    });
}

// Visible Gaussians sorted front to back, then a two-level counting sort into tiles. The scatter runs over
// fixed chunks of the depth order; the output does not depend on the chunking or the thread count.
template <typename S>
void BinTiles(StateT<S>* st) {
    const int64_t n = st->count;
    st->order.clear();
    st->order.reserve(static_cast<size_t>(n));
    std::vector<uint32_t> keys;
    keys.reserve(static_cast<size_t>(n));
    for (int64_t i = 0; i < n; ++i) {
        if (st->status[i] == internal::kVisible) {
            st->order.push_back(static_cast<int32_t>(i));
            keys.push_back(DepthKey(static_cast<double>(st->splats[i].depth)));
        }
    }
    RadixSort(&keys, &st->order);
    const int64_t m = static_cast<int64_t>(st->order.size());
    st->sorted.resize(static_cast<size_t>(m));
    const int num_tiles = st->tiles_x * st->tiles_y;
    st->pair_offsets.resize(static_cast<size_t>(m) + 1);
    st->pair_offsets[0] = 0;
    // Gather in depth order and count each Gaussian's tiles in parallel, then a (cheap) serial prefix sum.
    tbb::parallel_for(tbb::blocked_range<int64_t>(0, m, 4096), [&](const tbb::blocked_range<int64_t>& range) {
        for (int64_t r = range.begin(); r < range.end(); ++r) {
            st->sorted[r] = st->splats[st->order[r]];
            const int32_t* box = st->sorted[r].box;
            st->pair_offsets[r + 1] = int64_t(box[2] / kTileSize - box[0] / kTileSize + 1) *
                                      (box[3] / kTileSize - box[1] / kTileSize + 1);
        }
    });
    for (int64_t r = 0; r < m; ++r) st->pair_offsets[r + 1] += st->pair_offsets[r];
    const int64_t num_pairs = st->pair_offsets[m];
    constexpr int kChunks = 32;
    const int64_t chunk_size = (m + kChunks - 1) / kChunks;
    std::vector<int64_t> cursor(static_cast<size_t>(kChunks) * num_tiles, 0);
    auto for_chunk_tiles = [&](int chunk, auto&& visit) {
        const int64_t r0 = chunk * chunk_size, r1 = std::min(m, r0 + chunk_size);
        for (int64_t r = r0; r < r1; ++r) {
            const int32_t* box = st->sorted[r].box;
            int64_t pair = st->pair_offsets[r];
            for (int ty = box[1] / kTileSize; ty <= box[3] / kTileSize; ++ty) {
                for (int tx = box[0] / kTileSize; tx <= box[2] / kTileSize; ++tx) {
                    visit(r, pair++, ty * st->tiles_x + tx);
                }
            }
        }
    };
    tbb::parallel_for(0, kChunks, [&](int chunk) {
        int64_t* counts = cursor.data() + static_cast<size_t>(chunk) * num_tiles;
        for_chunk_tiles(chunk, [&](int64_t, int64_t, int tile) { ++counts[tile]; });
    });
    st->tile_offsets.assign(static_cast<size_t>(num_tiles) + 1, 0);
    int64_t run = 0;
    for (int t = 0; t < num_tiles; ++t) {
        st->tile_offsets[t] = run;
        for (int chunk = 0; chunk < kChunks; ++chunk) {
            int64_t& c = cursor[static_cast<size_t>(chunk) * num_tiles + t];
            const int64_t here = c;
            c = run;
            run += here;
        }
    }
    st->tile_offsets[num_tiles] = run;
    st->tile_entries.resize(static_cast<size_t>(num_pairs));
    st->pair_entries.resize(static_cast<size_t>(num_pairs));
    tbb::parallel_for(0, kChunks, [&](int chunk) {
        int64_t* cur = cursor.data() + static_cast<size_t>(chunk) * num_tiles;
        for_chunk_tiles(chunk, [&](int64_t r, int64_t pair, int tile) {
            const int64_t e = cur[tile]++;
            st->tile_entries[e] = static_cast<int32_t>(r);
            st->pair_entries[pair] = e;
        });
    });
}

// Front-to-back compositing of one tile (3DGS Eq. 3), 8 pixels at a time with per-lane state only, so the
// lane loops vectorise without reductions.
template <typename S>
void ForwardTile(int tile, const S background[3], bool write_state, StateT<S>* st, ImagesT<S>* out) {
    constexpr int kPixels = kTileSize * kTileSize;
    const int tx = tile % st->tiles_x, ty = tile / st->tiles_x;
    const int x0 = tx * kTileSize, y0 = ty * kTileSize;
    const int tw = std::min(kTileSize, st->width - x0), th = std::min(kTileSize, st->height - y0);
    // Per-pixel state, all of the scalar type (masks as 0/1) so every lane operation has one vector width.
    alignas(64) S trans[kPixels], cr[kPixels], cg[kPixels], cb[kPixels], dep[kPixels], wsum[kPixels];
    alignas(64) S live[kPixels], last[kPixels];
    int live_count = 0;
    for (int p = 0; p < kPixels; ++p) {
        const bool inside = (p % kTileSize) < tw && (p / kTileSize) < th;
        trans[p] = 1;
        cr[p] = cg[p] = cb[p] = dep[p] = wsum[p] = last[p] = 0;
        live[p] = inside ? S(1) : S(0);
        live_count += inside;
    }
    alignas(64) S lane_x[kTileSize];
    for (int l = 0; l < kTileSize; ++l) lane_x[l] = S(x0 + l) + S(0.5);
    const int64_t begin = st->tile_offsets[tile], end = st->tile_offsets[tile + 1];
    const S min_alpha = S(kMinAlpha), max_alpha = S(kMaxAlpha), min_t = S(kMinTransmittance);
    alignas(64) S in_box[kTileSize];
    for (int64_t e = begin; e < end && live_count > 0; ++e) {
        const Splat<S>& s = st->sorted[st->tile_entries[e]];
        const int lx0 = std::max(s.box[0] - x0, 0), lx1 = std::min(s.box[2] - x0, kTileSize - 1);
        const int ly0 = std::max(s.box[1] - y0, 0), ly1 = std::min(s.box[3] - y0, kTileSize - 1);
        for (int l = 0; l < kTileSize; ++l) in_box[l] = (l >= lx0 && l <= lx1) ? S(1) : S(0);
        const S index = static_cast<S>(e - begin + 1);
        const S u = s.u, v = s.v, a = s.a, b = s.b, c = s.c, o = s.opacity;
        const S col_r = s.color[0], col_g = s.color[1], col_b = s.color[2], z = s.depth;
        const int chunk0 = lx0 / kLanes, chunk1 = lx1 / kLanes;
        for (int y = ly0; y <= ly1; ++y) {
            const S dy = S(y0 + y) + S(0.5) - v;
            const S c_dy2 = S(-0.5) * c * dy * dy;
            for (int chunk = chunk0; chunk <= chunk1; ++chunk) {
                S* __restrict t_row = trans + y * kTileSize + chunk * kLanes;
                S* __restrict r_row = cr + y * kTileSize + chunk * kLanes;
                S* __restrict g_row = cg + y * kTileSize + chunk * kLanes;
                S* __restrict b_row = cb + y * kTileSize + chunk * kLanes;
                S* __restrict d_row = dep + y * kTileSize + chunk * kLanes;
                S* __restrict w_row = wsum + y * kTileSize + chunk * kLanes;
                S* __restrict live_row = live + y * kTileSize + chunk * kLanes;
                S* __restrict last_row = last + y * kTileSize + chunk * kLanes;
                const S* __restrict x_row = lane_x + chunk * kLanes;
                const S* __restrict box_row = in_box + chunk * kLanes;
                S stopped = 0;
                for (int l = 0; l < kLanes; ++l) {
                    const S dx = x_row[l] - u;
                    const S power = S(-0.5) * a * dx * dx + c_dy2 - b * dx * dy;
                    const S g = o * ExpNonPositive(power);
                    const S alpha = g < max_alpha ? g : max_alpha;
                    const S ok = (power <= S(0)) & (alpha >= min_alpha) ? box_row[l] * live_row[l] : S(0);
                    const S t = t_row[l];
                    const S next_t = t * (S(1) - alpha);
                    const S stop = next_t < min_t ? ok : S(0);
                    const S use = ok - stop;
                    const S weight = use * alpha * t;
                    r_row[l] += weight * col_r;
                    g_row[l] += weight * col_g;
                    b_row[l] += weight * col_b;
                    d_row[l] += weight * z;
                    w_row[l] += weight;
                    t_row[l] = use > S(0) ? next_t : t;
                    last_row[l] = use > S(0) ? index : last_row[l];
                    live_row[l] -= stop;
                    stopped += stop;
                }
                live_count -= static_cast<int>(stopped);
            }
        }
    }
    for (int y = 0; y < th; ++y) {
        for (int x = 0; x < tw; ++x) {
            const int p = y * kTileSize + x;
            const size_t pix = static_cast<size_t>(y0 + y) * st->width + (x0 + x);
            out->rgb[pix * 3 + 0] = cr[p] + trans[p] * background[0];
            out->rgb[pix * 3 + 1] = cg[p] + trans[p] * background[1];
            out->rgb[pix * 3 + 2] = cb[p] + trans[p] * background[2];
            out->alpha[pix] = S(1) - trans[p];
            out->depth[pix] = dep[p];
            const S ed = wsum[p] > S(0) ? dep[p] / wsum[p] : S(0);
            out->depth_expected[pix] = ed;
            if (!write_state) continue;
            st->final_t[pix] = trans[p];
            st->weight_sum[pix] = wsum[p];
            st->depth_expected[pix] = ed;
            st->last[pix] = static_cast<int32_t>(last[p]);
        }
    }
}

int EvaluatedDegree(int view_degree, const RenderOptions& options) {
    return options.sh_degree < 0 ? view_degree : std::min(options.sh_degree, view_degree);
}

// Per (tile, Gaussian) pair partial derivatives w.r.t. the splat's 2D quantities.
enum PairGrad { kGu, kGv, kGa, kGb, kGc, kGo, kGr, kGg, kGbl, kGz, kPairGrads };

// Back to front over one tile: T ← T/(1 − α) recovers each contribution's transmittance; Q carries the
// cotangent-weighted sum of everything behind (colour, depth, background) minus the alpha term, so
// dL/dα_i = T_i (g_C·c_i + g_D z_i) − Q/(1 − α_i).
template <typename S>
void BackwardTile(int tile, const S background[3], const StateT<S>& st, const GradImagesT<S>& grad_out,
                  S* pair_grads) {
    constexpr int kPixels = kTileSize * kTileSize;
    const int tx = tile % st.tiles_x, ty = tile / st.tiles_x;
    const int x0 = tx * kTileSize, y0 = ty * kTileSize;
    const int tw = std::min(kTileSize, st.width - x0), th = std::min(kTileSize, st.height - y0);
    alignas(64) S trans[kPixels], q[kPixels], gr[kPixels], gg[kPixels], gb[kPixels], gd[kPixels];
    alignas(64) int32_t last[kPixels];
    int32_t max_last = 0;
    const bool has_rgb = grad_out.rgb != nullptr, has_alpha = grad_out.alpha != nullptr;
    const bool has_d = grad_out.depth != nullptr, has_ed = grad_out.depth_expected != nullptr;
    for (int p = 0; p < kPixels; ++p) {
        const int x = p % kTileSize, y = p / kTileSize;
        if (x >= tw || y >= th) {
            trans[p] = 1;
            q[p] = gr[p] = gg[p] = gb[p] = gd[p] = 0;
            last[p] = 0;
            continue;
        }
        const size_t pix = static_cast<size_t>(y0 + y) * st.width + (x0 + x);
        const S t_final = st.final_t[pix];
        const S g_r = has_rgb ? grad_out.rgb[pix * 3 + 0] : S(0);
        const S g_g = has_rgb ? grad_out.rgb[pix * 3 + 1] : S(0);
        const S g_b = has_rgb ? grad_out.rgb[pix * 3 + 2] : S(0);
        S g_alpha = has_alpha ? grad_out.alpha[pix] : S(0);
        S g_depth = has_d ? grad_out.depth[pix] : S(0);
        if (has_ed && st.weight_sum[pix] > S(0)) {
            // ED = D / Σw and Σw = 1 − T_final: dED/dD = 1/Σw, dED/dΣw = −ED/Σw (an alpha-like term).
            const S g_ed = grad_out.depth_expected[pix];
            g_depth += g_ed / st.weight_sum[pix];
            g_alpha -= g_ed * st.depth_expected[pix] / st.weight_sum[pix];
        }
        trans[p] = t_final;
        q[p] = t_final * (g_r * background[0] + g_g * background[1] + g_b * background[2] - g_alpha);
        gr[p] = g_r;
        gg[p] = g_g;
        gb[p] = g_b;
        gd[p] = g_depth;
        last[p] = st.last[pix];
        max_last = std::max(max_last, last[p]);
    }
    alignas(64) S lane_x[kTileSize];
    for (int l = 0; l < kTileSize; ++l) lane_x[l] = S(x0 + l) + S(0.5);
    const int64_t begin = st.tile_offsets[tile];
    const S min_alpha = S(kMinAlpha), max_alpha = S(kMaxAlpha);
    alignas(64) S acc[kPairGrads][kLanes];
    std::fill(pair_grads + (begin + max_last) * kPairGrads, pair_grads + st.tile_offsets[tile + 1] * kPairGrads,
              S(0));  // pairs behind every pixel's last contributor
    for (int64_t e = begin + max_last - 1; e >= begin; --e) {
        const Splat<S>& s = st.sorted[st.tile_entries[e]];
        const int lx0 = std::max(s.box[0] - x0, 0), lx1 = std::min(s.box[2] - x0, kTileSize - 1);
        const int ly0 = std::max(s.box[1] - y0, 0), ly1 = std::min(s.box[3] - y0, kTileSize - 1);
        const int32_t index = static_cast<int32_t>(e - begin);
        const S u = s.u, v = s.v, a = s.a, b = s.b, c = s.c, o = s.opacity;
        const S col_r = s.color[0], col_g = s.color[1], col_b = s.color[2], z = s.depth;
        for (auto& row : acc) std::fill(row, row + kLanes, S(0));
        for (int y = ly0; y <= ly1; ++y) {
            const S dy = S(y0 + y) + S(0.5) - v;
            const S c_dy2 = S(-0.5) * c * dy * dy;
            for (int chunk = lx0 / kLanes; chunk <= lx1 / kLanes; ++chunk) {
                const int base = y * kTileSize + chunk * kLanes;
                for (int l = 0; l < kLanes; ++l) {
                    const int lx = chunk * kLanes + l;
                    const int p = base + l;
                    const S dx = lane_x[lx] - u;
                    const S power = S(-0.5) * a * dx * dx + c_dy2 - b * dx * dy;
                    const S gauss = ExpNonPositive(power);
                    const S raw_alpha = o * gauss;
                    const S alpha = std::min(max_alpha, raw_alpha);
                    const bool use = lx >= lx0 && lx <= lx1 && index < last[p] && power <= S(0) &&
                                     alpha >= min_alpha;
                    const S one_minus = S(1) - alpha;
                    const S t_here = trans[p] / one_minus;
                    const S weight = alpha * t_here;
                    const S g_weight = gr[p] * col_r + gg[p] * col_g + gb[p] * col_b + gd[p] * z;
                    const S g_alpha = t_here * g_weight - q[p] / one_minus;
                    const S g_alpha_raw = raw_alpha <= max_alpha ? g_alpha : S(0);
                    const S g_power = use ? g_alpha_raw * alpha : S(0);
                    const S w_used = use ? weight : S(0);
                    acc[kGr][l] += w_used * gr[p];
                    acc[kGg][l] += w_used * gg[p];
                    acc[kGbl][l] += w_used * gb[p];
                    acc[kGz][l] += w_used * gd[p];
                    acc[kGo][l] += use ? g_alpha_raw * gauss : S(0);
                    acc[kGu][l] += g_power * (a * dx + b * dy);
                    acc[kGv][l] += g_power * (c * dy + b * dx);
                    acc[kGa][l] += S(-0.5) * g_power * dx * dx;
                    acc[kGb][l] += -g_power * dx * dy;
                    acc[kGc][l] += S(-0.5) * g_power * dy * dy;
                    q[p] += w_used * g_weight;
                    trans[p] = use ? t_here : trans[p];
                }
            }
        }
        S* dst = pair_grads + e * kPairGrads;
        for (int k = 0; k < kPairGrads; ++k) {
            S sum = 0;
            for (int l = 0; l < kLanes; ++l) sum += acc[k][l];
            dst[k] = sum;
        }
    }
}

namespace sse {
#define GH_LANES 4
#include "splat/rasterize_kernels.inc"
#undef GH_LANES
}  // namespace sse

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define GH_SPLAT_HAVE_AVX2 1
#pragma GCC push_options
#pragma GCC target("avx2,fma")
namespace avx2 {
#define GH_LANES 8
#include "splat/rasterize_kernels.inc"
#undef GH_LANES
}  // namespace avx2
#pragma GCC pop_options
#endif

// AVX2 kernels when the CPU has them. The build has no -march flag: fixed-size Eigen members change alignment
// (and so struct layout) with AVX, so only these Eigen-free functions are compiled for it.
bool UseAvx2() {
#ifdef GH_SPLAT_HAVE_AVX2
    // GH_SPLAT_NO_AVX2=1 forces the SSE2 kernels (tests run both).
    static const bool has = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") &&
                            std::getenv("GH_SPLAT_NO_AVX2") == nullptr;
    return has;
#else
    return false;
#endif
}

template <>
void ForwardTile<float>(int tile, const float background[3], bool write_state, StateT<float>* st,
                        ImagesT<float>* out) {
#ifdef GH_SPLAT_HAVE_AVX2
    if (UseAvx2()) return avx2::ForwardTileF(tile, background, write_state, st, out);
#endif
    sse::ForwardTileF(tile, background, write_state, st, out);
}

template <>
void BackwardTile<float>(int tile, const float background[3], const StateT<float>& st,
                         const GradImagesT<float>& grad_out, float* pair_grads) {
#ifdef GH_SPLAT_HAVE_AVX2
    if (UseAvx2()) return avx2::BackwardTileF(tile, background, st, grad_out, pair_grads);
#endif
    sse::BackwardTileF(tile, background, st, grad_out, pair_grads);
}

// Chains one Gaussian's 2D gradients back to its stored parameters (the transpose of Project).
template <typename S>
void BackwardGaussian(const GaussiansT<S>& g, int64_t i, const CameraS<S>& cam, int degree, bool antialiased,
                      const Projection<S>& w, const Splat<S>& s, const S* g2d, GradsT<S>* grads) {
    const int k_stored = NumShCoeffs(g.sh_degree);
    const S* mean = g.means + i * 3;
    const S* coeffs = g.sh + i * k_stored * 3;
    S g_mean[3] = {0, 0, 0};
    S g_p[3] = {0, 0, g2d[kGz]};

    // Colour: clamp, SH, then the normalised view direction.
    const S g_color[3] = {g2d[kGr], g2d[kGg], g2d[kGbl]};
    S g_sh_out[3];
    for (int c = 0; c < 3; ++c) g_sh_out[c] = w.sh_out[c] + S(0.5) > S(0) ? g_color[c] : S(0);
    S g_dir[3] = {0, 0, 0};
    EvalShVjp<S>(degree, coeffs, w.dir, g_sh_out, grads->sh.data() + i * k_stored * 3, g_dir);
    const S dot = g_dir[0] * w.dir[0] + g_dir[1] * w.dir[1] + g_dir[2] * w.dir[2];
    for (int k = 0; k < 3; ++k) g_mean[k] += (g_dir[k] - w.dir[k] * dot) / w.dir_len;

    // Opacity: o_eff = sigmoid(logit)·ρ.
    grads->opacities[i] += g2d[kGo] * w.rho * w.opacity * (S(1) - w.opacity);
    const S g_rho = g2d[kGo] * w.opacity;

    // Conic = (Σ + 0.3 I)⁻¹: dΣ = −K G K with G the symmetric cotangent (off-diagonals halved).
    const S ga = g2d[kGa], gb = g2d[kGb] * S(0.5), gc = g2d[kGc];
    const S x00 = ga * s.a + gb * s.b, x01 = ga * s.b + gb * s.c;
    const S x10 = gb * s.a + gc * s.b, x11 = gb * s.b + gc * s.c;
    S g_cov_a = -(s.a * x00 + s.b * x10);
    S g_cov_b = -2 * (s.a * x01 + s.b * x11);
    S g_cov_c = -(s.b * x01 + s.c * x11);
    if (antialiased && !w.rho_clamped) {
        const S g_ratio = g_rho * S(0.5) / w.rho;
        const S A = w.cov2[0], B = w.cov2[1], C = w.cov2[2];
        const S det = A * C - B * B, dd = w.det_dilated, inv_dd2 = S(1) / (dd * dd);
        g_cov_a += g_ratio * (C * dd - det * (C + S(kLowPass))) * inv_dd2;
        g_cov_c += g_ratio * (A * dd - det * (A + S(kLowPass))) * inv_dd2;
        g_cov_b += g_ratio * (-2 * B * dd + 2 * B * det) * inv_dd2;
    }
    // Σ2 = M Σ3 Mᵀ with M = J W: dΣ3 = Mᵀ G2 M, dM = 2 G2 M Σ3.
    const S g2[4] = {g_cov_a, g_cov_b * S(0.5), g_cov_b * S(0.5), g_cov_c};
    S gm_t[6];  // G2 M (2×3)
    for (int r = 0; r < 2; ++r) {
        for (int c = 0; c < 3; ++c) gm_t[r * 3 + c] = g2[r * 2 + 0] * w.jw[c] + g2[r * 2 + 1] * w.jw[3 + c];
    }
    S g_cov3[9];
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) g_cov3[r * 3 + c] = w.jw[r] * gm_t[c] + w.jw[3 + r] * gm_t[3 + c];
    }
    S g_jw[6];
    for (int r = 0; r < 2; ++r) {
        for (int c = 0; c < 3; ++c) {
            g_jw[r * 3 + c] = 2 * (gm_t[r * 3 + 0] * w.cov3[c] + gm_t[r * 3 + 1] * w.cov3[3 + c] +
                                   gm_t[r * 3 + 2] * w.cov3[6 + c]);
        }
    }
    // J W → J (row r of J W is Σ_k J[r][k] W[k][:]).
    const S gj00 = g_jw[0] * cam.rot[0] + g_jw[1] * cam.rot[1] + g_jw[2] * cam.rot[2];
    const S gj02 = g_jw[0] * cam.rot[6] + g_jw[1] * cam.rot[7] + g_jw[2] * cam.rot[8];
    const S gj11 = g_jw[3] * cam.rot[3] + g_jw[4] * cam.rot[4] + g_jw[5] * cam.rot[5];
    const S gj12 = g_jw[3] * cam.rot[6] + g_jw[4] * cam.rot[7] + g_jw[5] * cam.rot[8];
    // J = [fx/z, 0, −fx r_x/z; 0, fy/z, −fy r_y/z] with r = x/z unless clamped (then a constant: no gradient
    // through the clamped coordinate).
    const S z = w.p[2], inv_z = S(1) / z, inv_z2 = inv_z * inv_z;
    g_p[2] += -cam.fx * inv_z2 * gj00 - cam.fy * inv_z2 * gj11;
    if (w.clamp_x) {
        g_p[2] += cam.fx * w.rx * inv_z2 * gj02;
    } else {
        g_p[0] += -cam.fx * inv_z2 * gj02;
        g_p[2] += 2 * cam.fx * w.p[0] * inv_z2 * inv_z * gj02;
    }
    if (w.clamp_y) {
        g_p[2] += cam.fy * w.ry * inv_z2 * gj12;
    } else {
        g_p[1] += -cam.fy * inv_z2 * gj12;
        g_p[2] += 2 * cam.fy * w.p[1] * inv_z2 * inv_z * gj12;
    }
    // Projection u = fx x/z + cx, v = fy y/z + cy.
    g_p[0] += cam.fx * inv_z * g2d[kGu];
    g_p[1] += cam.fy * inv_z * g2d[kGv];
    g_p[2] += -(cam.fx * w.p[0] * g2d[kGu] + cam.fy * w.p[1] * g2d[kGv]) * inv_z2;
    for (int k = 0; k < 3; ++k) {
        g_mean[k] += cam.rot[k] * g_p[0] + cam.rot[3 + k] * g_p[1] + cam.rot[6 + k] * g_p[2];
    }
    for (int k = 0; k < 3; ++k) grads->means[i * 3 + k] += g_mean[k];
    (void)mean;

    // Σ3 = Mq Mqᵀ, Mq = R(q) diag(s): dMq = 2 G3 Mq.
    S g_rq[9];
    S g_scale[3] = {0, 0, 0};
    for (int r = 0; r < 3; ++r) {
        for (int k = 0; k < 3; ++k) {
            const S g_mq = 2 * (g_cov3[r * 3 + 0] * w.mq[k] + g_cov3[r * 3 + 1] * w.mq[3 + k] +
                                g_cov3[r * 3 + 2] * w.mq[6 + k]);
            g_scale[k] += g_mq * w.rq[r * 3 + k];
            g_rq[r * 3 + k] = g_mq * w.scale[k];
        }
    }
    for (int k = 0; k < 3; ++k) grads->log_scales[i * 3 + k] += g_scale[k] * w.scale[k];
    const S qw = w.qn[0], qx = w.qn[1], qy = w.qn[2], qz = w.qn[3];
    const S* G = g_rq;
    S g_qn[4];
    g_qn[0] = 2 * (-qz * G[1] + qy * G[2] + qz * G[3] - qx * G[5] - qy * G[6] + qx * G[7]);
    g_qn[1] = 2 * (qy * G[1] + qz * G[2] + qy * G[3] - 2 * qx * G[4] - qw * G[5] + qz * G[6] + qw * G[7] -
                   2 * qx * G[8]);
    g_qn[2] = 2 * (-2 * qy * G[0] + qx * G[1] + qw * G[2] + qx * G[3] + qz * G[5] - qw * G[6] + qz * G[7] -
                   2 * qy * G[8]);
    g_qn[3] = 2 * (-2 * qz * G[0] - qw * G[1] + qx * G[2] + qw * G[3] - 2 * qz * G[4] + qy * G[5] + qx * G[6] +
                   qy * G[7]);
    const S qdot = g_qn[0] * qw + g_qn[1] * qx + g_qn[2] * qy + g_qn[3] * qz;
    for (int k = 0; k < 4; ++k) grads->quats[i * 4 + k] += (g_qn[k] - w.qn[k] * qdot) / w.qnorm;
}

}  // namespace

namespace internal {

template <typename S>
void RenderT(const GaussiansT<S>& gaussians, const Camera& camera, const RenderOptions& options,
             ImagesT<S>* out, StateT<S>* state) {
    StateT<S> local;
    StateT<S>* st = state ? state : &local;
    const int width = std::max(camera.width, 0), height = std::max(camera.height, 0);
    const size_t pixels = static_cast<size_t>(width) * height;
    out->width = width;
    out->height = height;
    out->rgb.assign(pixels * 3, S(0));
    out->alpha.assign(pixels, S(0));
    out->depth.assign(pixels, S(0));
    out->depth_expected.assign(pixels, S(0));
    st->width = width;
    st->height = height;
    st->tiles_x = (width + kTileSize - 1) / kTileSize;
    st->tiles_y = (height + kTileSize - 1) / kTileSize;
    st->count = std::max<int64_t>(gaussians.count, 0);
    st->sh_degree = EvaluatedDegree(gaussians.sh_degree, options);
    // Every pixel is written by its tile below: no fill needed (the state is reused across frames).
    // Without a caller's state nothing reads them: not even allocated.
    const bool write_state = state != nullptr;
    if (write_state) {
        st->final_t.resize(pixels);
        st->weight_sum.resize(pixels);
        st->depth_expected.resize(pixels);
        st->last.resize(pixels);
    }
    const S background[3] = {static_cast<S>(options.background[0]), static_cast<S>(options.background[1]),
                             static_cast<S>(options.background[2])};
    const CameraS<S> cam = ConvertCamera<S>(camera);
    const bool camera_ok = width > 0 && height > 0 && std::isfinite(camera.fx) && std::isfinite(camera.fy) &&
                           camera.fx > 0 && camera.fy > 0 && camera.world_to_camera.allFinite();
    if (camera_ok) {
        Preprocess<S>(gaussians, cam, options, st->sh_degree, st);
    } else {
        st->status.assign(static_cast<size_t>(st->count), kCulled);
        st->splats.resize(static_cast<size_t>(st->count));
    }
    out->num_visible = 0;
    out->num_skipped_invalid = 0;
    for (uint8_t s : st->status) {
        out->num_visible += s == kVisible;
        out->num_skipped_invalid += s == kInvalid;
    }
    BinTiles<S>(st);
    tbb::parallel_for(tbb::blocked_range<int>(0, st->tiles_x * st->tiles_y, 1),
                      [&](const tbb::blocked_range<int>& range) {
                          for (int t = range.begin(); t < range.end(); ++t) {
                              ForwardTile<S>(t, background, write_state, st, out);
                          }
                      });
}

template <typename S>
void RenderBackwardT(const GaussiansT<S>& gaussians, const Camera& camera, const RenderOptions& options,
                     const StateT<S>& st, const GradImagesT<S>& grad_output, GradsT<S>* grads) {
    const int64_t n = std::max<int64_t>(gaussians.count, 0);
    const size_t k_stored = static_cast<size_t>(NumShCoeffs(gaussians.sh_degree));
    auto ensure = [](std::vector<S>* v, size_t size) {
        if (v->empty()) v->assign(size, S(0));
    };
    ensure(&grads->means, n * 3);
    ensure(&grads->log_scales, n * 3);
    ensure(&grads->quats, n * 4);
    ensure(&grads->opacities, n);
    ensure(&grads->sh, n * k_stored * 3);
    if (st.count != n || st.order.empty()) return;
    const S background[3] = {static_cast<S>(options.background[0]), static_cast<S>(options.background[1]),
                             static_cast<S>(options.background[2])};
    const int64_t num_pairs = static_cast<int64_t>(st.tile_entries.size());
    // Every slot is written by its tile (zeros past the tile's last contributor): no fill here.
    std::unique_ptr<S[]> pair_grads(new S[static_cast<size_t>(num_pairs) * kPairGrads]);
    tbb::parallel_for(tbb::blocked_range<int>(0, st.tiles_x * st.tiles_y, 1),
                      [&](const tbb::blocked_range<int>& range) {
                          for (int t = range.begin(); t < range.end(); ++t) {
                              BackwardTile<S>(t, background, st, grad_output, pair_grads.get());
                          }
                      });
    const CameraS<S> cam = ConvertCamera<S>(camera);
    const S near_plane = static_cast<S>(options.near_plane);
    const int64_t m = static_cast<int64_t>(st.order.size());
    tbb::parallel_for(tbb::blocked_range<int64_t>(0, m, 256), [&](const tbb::blocked_range<int64_t>& range) {
        Projection<S> proj;
        Splat<S> splat;
        for (int64_t r = range.begin(); r < range.end(); ++r) {
            const int64_t i = st.order[r];
            S g2d[kPairGrads] = {};
            bool any = false;
            for (int64_t pair = st.pair_offsets[r]; pair < st.pair_offsets[r + 1]; ++pair) {
                const S* src = pair_grads.get() + st.pair_entries[pair] * kPairGrads;
                for (int k = 0; k < kPairGrads; ++k) {
                    g2d[k] += src[k];
                    any = any || src[k] != S(0);
                }
            }
            if (!any) continue;
            if (Project<S>(gaussians, i, cam, st.sh_degree, options.antialiased, near_plane, &proj, &splat,
                           /*tight_box=*/false) != kVisible) {
                continue;  // parameters changed since the forward pass
            }
            BackwardGaussian<S>(gaussians, i, cam, st.sh_degree, options.antialiased, proj, splat, g2d, grads);
        }
    });
}

template void RenderT<float>(const GaussiansT<float>&, const Camera&, const RenderOptions&, ImagesT<float>*,
                             StateT<float>*);
template void RenderT<double>(const GaussiansT<double>&, const Camera&, const RenderOptions&, ImagesT<double>*,
                              StateT<double>*);
template void RenderBackwardT<float>(const GaussiansT<float>&, const Camera&, const RenderOptions&,
                                     const StateT<float>&, const GradImagesT<float>&, GradsT<float>*);
template void RenderBackwardT<double>(const GaussiansT<double>&, const Camera&, const RenderOptions&,
                                      const StateT<double>&, const GradImagesT<double>&, GradsT<double>*);

}  // namespace internal

namespace {

GaussiansT<float> ToInternal(const GaussianView& view) {
    GaussiansT<float> g;
    g.count = view.count;
    g.sh_degree = view.sh_degree;
    g.means = view.means;
    g.log_scales = view.log_scales;
    g.quats = view.quats;
    g.opacities = view.opacities;
    g.sh = view.sh;
    return g;
}

}  // namespace

RenderOutput Render(const GaussianView& gaussians, const Camera& camera, const RenderOptions& options,
                    RenderState* state) {
    ImagesT<float> images;
    internal::RenderT<float>(ToInternal(gaussians), camera, options, &images,
                             state ? &state->impl().state : nullptr);
    RenderOutput out;
    out.width = images.width;
    out.height = images.height;
    out.rgb = std::move(images.rgb);
    out.alpha = std::move(images.alpha);
    out.depth = std::move(images.depth);
    out.depth_expected = std::move(images.depth_expected);
    out.num_visible = images.num_visible;
    out.num_skipped_invalid = images.num_skipped_invalid;
    return out;
}

void RenderBackward(const GaussianView& gaussians, const Camera& camera, const RenderOptions& options,
                    const RenderState& state, const RenderGradients& grad_output, GaussianGradients* grads) {
    const size_t pixels = static_cast<size_t>(std::max(camera.width, 0)) * std::max(camera.height, 0);
    auto pick = [&](const std::vector<float>& v, size_t channels, const char* name) -> const float* {
        if (v.empty()) return nullptr;
        if (v.size() != pixels * channels) {
            throw std::invalid_argument(std::string("RenderBackward: gradient image '") + name +
                                        "' has the wrong size");
        }
        return v.data();
    };
    GradImagesT<float> g;
    g.rgb = pick(grad_output.rgb, 3, "rgb");
    g.alpha = pick(grad_output.alpha, 1, "alpha");
    g.depth = pick(grad_output.depth, 1, "depth");
    g.depth_expected = pick(grad_output.depth_expected, 1, "depth_expected");
    GradsT<float> out;
    out.means.swap(grads->means);
    out.log_scales.swap(grads->log_scales);
    out.quats.swap(grads->quats);
    out.opacities.swap(grads->opacities);
    out.sh.swap(grads->sh);
    internal::RenderBackwardT<float>(ToInternal(gaussians), camera, options, state.impl().state, g, &out);
    grads->means.swap(out.means);
    grads->log_scales.swap(out.log_scales);
    grads->quats.swap(out.quats);
    grads->opacities.swap(out.opacities);
    grads->sh.swap(out.sh);
}

}  // namespace gh::splat
