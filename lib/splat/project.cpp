// Per-Gaussian preprocessing: projection to a 2D splat (3DGS Eqs. 5–6, EWA, Mip-Splatting Eq. 10) and its
// transpose for the backward pass.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>

#include "splat/rasterize_internal.h"
#include "splat/sh.h"

namespace gh::splat::internal {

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

template <typename S>
uint8_t Project(const GaussiansT<S>& g, int64_t i, const CameraS<S>& cam, int degree, bool antialiased,
                S near_plane, Projection<S>* proj, Splat<S>* splat, bool tight_box) {
    Projection<S>& w = *proj;
    const int k_stored = NumShCoeffs(g.sh_degree);
    const S* mean = g.means + i * 3;
    const S* log_scale = g.log_scales + i * 3;
    const S* quat = g.quats + i * 4;
    const S* coeffs = g.sh + i * k_stored * 3;
    if (!AllFinite(mean, 3) || !AllFinite(log_scale, 3) || !AllFinite(quat, 4) ||
        !std::isfinite(g.opacities[i]) || !AllFinite(coeffs, NumShCoeffs(degree) * 3)) {
        return kInvalid;
    }
    for (int r = 0; r < 3; ++r) {
        w.p[r] = cam.rot[r * 3 + 0] * mean[0] + cam.rot[r * 3 + 1] * mean[1] + cam.rot[r * 3 + 2] * mean[2] +
                 cam.trans[r];
    }
    if (!AllFinite(w.p, 3)) return kInvalid;
    if (!(w.p[2] > near_plane)) return kCulled;

    // Σ = R S Sᵀ Rᵀ (3DGS Eq. 6).
    const S qq = quat[0] * quat[0] + quat[1] * quat[1] + quat[2] * quat[2] + quat[3] * quat[3];
    if (!(qq > S(1e-20)) || !std::isfinite(qq)) return kInvalid;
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
    if (!AllFinite(w.scale, 3)) return kInvalid;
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
        return kInvalid;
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
        return kInvalid;
    }
    w.opacity = S(1) / (S(1) + std::exp(-g.opacities[i]));
    s.opacity = w.opacity * w.rho;
    if (!(s.opacity >= S(kMinAlpha))) return kCulled;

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
        return kCulled;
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
    return kVisible;
}

template <typename S>
void Preprocess(const GaussiansT<S>& g, const CameraS<S>& cam, const RenderOptions& options, int degree,
                StateT<S>* st) {
    const int64_t n = g.count;
    st->status.assign(static_cast<size_t>(n), kCulled);
    st->splats.resize(static_cast<size_t>(n));
    const S near_plane = static_cast<S>(options.near_plane);
    tbb::parallel_for(tbb::blocked_range<int64_t>(0, n, 1024), [&](const tbb::blocked_range<int64_t>& range) {
        Projection<S> proj;
        for (int64_t i = range.begin(); i < range.end(); ++i) {
            st->status[i] = Project<S>(g, i, cam, degree, options.antialiased, near_plane, &proj, &st->splats[i]);
        }
    });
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

#define GH_INSTANTIATE(S)                                                                                      \
    template CameraS<S> ConvertCamera<S>(const Camera&);                                                       \
    template uint8_t Project<S>(const GaussiansT<S>&, int64_t, const CameraS<S>&, int, bool, S, Projection<S>*, \
                                Splat<S>*, bool);                                                              \
    template void Preprocess<S>(const GaussiansT<S>&, const CameraS<S>&, const RenderOptions&, int, StateT<S>*); \
    template void BackwardGaussian<S>(const GaussiansT<S>&, int64_t, const CameraS<S>&, int, bool,              \
                                      const Projection<S>&, const Splat<S>&, const S*, GradsT<S>*);
GH_INSTANTIATE(float)
GH_INSTANTIATE(double)
#undef GH_INSTANTIATE

}  // namespace gh::splat::internal
