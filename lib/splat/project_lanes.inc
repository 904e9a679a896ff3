// One source for every Gaussian's preprocessing and its transpose, generic over the lane type: L = double or
// float (one Gaussian at a time) or the vector lane type F of lanes_vec.inc (4 or 8 Gaussians at a time,
// SoA). Masks are decltype(L < L): bool or M. Included inside the namespace that instantiates it, after
// sh_basis.inc and the lane helpers: by project.cpp for the scalar lanes, by kernels.inc for each ISA's
// vectors. NOLINT(build/header_guard): meant for multiple inclusion.

template <typename L>
using MaskOf = decltype(L(0) < L(0));

// The stored parameters of one lane's Gaussian (SH: the evaluated degree's coefficients, k·3 + c).
template <typename L>
struct LaneGaussians {
    L mean[3], log_scale[3], quat[4], logit;
    L sh[48];
};

// Every intermediate of the projection (the backward pass recomputes it with the same code) and the splat.
template <typename L>
struct LaneProjection {
    using Mask = MaskOf<L>;
    L p[3];   // view-space mean
    L qn[4];  // normalised quaternion
    L qnorm;
    L scale[3];
    L rq[9];    // R(q)
    L mq[9];    // R(q)·diag(s)
    L cov3[9];  // world-space 3D covariance
    L rx, ry;   // clamped x/z, y/z
    Mask clamp_x, clamp_y;
    L jw[6];    // J·W (2×3), W the camera rotation
    L cov2[3];  // 2D covariance before the low-pass (A, B, C)
    L det_dilated;
    Mask rho_clamped;
    L rho;
    L opacity;  // sigmoid(logit)
    L dir[3];   // unit view direction (camera centre → mean)
    L dir_len;
    L sh_out[3];  // SH before the +0.5 and clamp
    // The splat: mean in pixels, conic, effective opacity, colour, depth, 3σ radius.
    L u, v, a, b, c, o_eff, color[3], depth, radius;
};

// dL/d(stored parameter) of one lane's Gaussian.
template <typename L>
struct LaneGrads {
    L mean[3], log_scale[3], quat[4], logit;
    L sh[48];
};

// Projects each lane's Gaussian (3DGS Eqs. 5–6, EWA with the Jacobian at the clamped point, the 0.3 low-pass,
// Mip-Splatting Eq. 10). *invalid / *culled mark the lanes that failed a check, the first failing check
// deciding, as in a scalar loop that returns at it (the pixel box is checked by the caller).
template <typename L, typename S>
void ProjectLanes(const LaneGaussians<L>& g, const CameraS<S>& cam, int degree, bool antialiased,
                  S near_plane, LaneProjection<L>* proj, MaskOf<L>* invalid, MaskOf<L>* culled) {
    using Mask = MaskOf<L>;
    LaneProjection<L>& w = *proj;
    const Mask none = L(0) < L(0);
    Mask decided = none;
    *invalid = none;
    *culled = none;
    auto mark = [&](Mask cond, bool is_invalid) {
        const Mask fresh = And(cond, Not(decided));
        if (is_invalid) {
            *invalid = Or(*invalid, fresh);
        } else {
            *culled = Or(*culled, fresh);
        }
        decided = Or(decided, cond);
    };
    auto finite = [](const L* x, int n) {
        Mask ok = Not(L(0) < L(0));
        for (int k = 0; k < n; ++k) ok = And(ok, IsFinite(x[k]));
        return ok;
    };
    Mask params_ok =
        And(And(finite(g.mean, 3), finite(g.log_scale, 3)), And(finite(g.quat, 4), IsFinite(g.logit)));
    params_ok = And(params_ok, finite(g.sh, (degree + 1) * (degree + 1) * 3));
    mark(Not(params_ok), true);
    for (int r = 0; r < 3; ++r) {
        w.p[r] = L(cam.rot[r * 3 + 0]) * g.mean[0] + L(cam.rot[r * 3 + 1]) * g.mean[1] +
                 L(cam.rot[r * 3 + 2]) * g.mean[2] + L(cam.trans[r]);
    }
    mark(Not(finite(w.p, 3)), true);
    mark(Not(w.p[2] > L(near_plane)), false);

    // Σ = R S Sᵀ Rᵀ (3DGS Eq. 6).
    const L qq =
        g.quat[0] * g.quat[0] + g.quat[1] * g.quat[1] + g.quat[2] * g.quat[2] + g.quat[3] * g.quat[3];
    mark(Or(Not(qq > L(1e-20)), Not(IsFinite(qq))), true);
    w.qnorm = Sqrt(qq);
    for (int k = 0; k < 4; ++k) w.qn[k] = g.quat[k] / w.qnorm;
    const L qw = w.qn[0], qx = w.qn[1], qy = w.qn[2], qz = w.qn[3];
    L* rq = w.rq;
    rq[0] = L(1) - L(2) * (qy * qy + qz * qz);
    rq[1] = L(2) * (qx * qy - qw * qz);
    rq[2] = L(2) * (qx * qz + qw * qy);
    rq[3] = L(2) * (qx * qy + qw * qz);
    rq[4] = L(1) - L(2) * (qx * qx + qz * qz);
    rq[5] = L(2) * (qy * qz - qw * qx);
    rq[6] = L(2) * (qx * qz - qw * qy);
    rq[7] = L(2) * (qy * qz + qw * qx);
    rq[8] = L(1) - L(2) * (qx * qx + qy * qy);
    for (int k = 0; k < 3; ++k) w.scale[k] = Exp(g.log_scale[k]);
    mark(Not(finite(w.scale, 3)), true);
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
    const L z = w.p[2];
    const L inv_z = L(1) / z;
    const L rx = w.p[0] * inv_z, ry = w.p[1] * inv_z;
    const L lim_x = L(cam.lim_x), lim_y = L(cam.lim_y);
    w.clamp_x = Abs(rx) > lim_x;
    w.clamp_y = Abs(ry) > lim_y;
    w.rx = Min(lim_x, Max(-lim_x, rx));
    w.ry = Min(lim_y, Max(-lim_y, ry));
    const L fx = L(cam.fx), fy = L(cam.fy);
    const L j00 = fx * inv_z, j02 = -fx * w.rx * inv_z;
    const L j11 = fy * inv_z, j12 = -fy * w.ry * inv_z;
    for (int c = 0; c < 3; ++c) {
        w.jw[c] = j00 * L(cam.rot[c]) + j02 * L(cam.rot[6 + c]);
        w.jw[3 + c] = j11 * L(cam.rot[3 + c]) + j12 * L(cam.rot[6 + c]);
    }
    L t[6];  // (J W) Σ, 2×3
    for (int r = 0; r < 2; ++r) {
        for (int c = 0; c < 3; ++c) {
            t[r * 3 + c] = w.jw[r * 3 + 0] * w.cov3[c] + w.jw[r * 3 + 1] * w.cov3[3 + c] +
                           w.jw[r * 3 + 2] * w.cov3[6 + c];
        }
    }
    w.cov2[0] = t[0] * w.jw[0] + t[1] * w.jw[1] + t[2] * w.jw[2];
    w.cov2[1] = t[0] * w.jw[3] + t[1] * w.jw[4] + t[2] * w.jw[5];
    w.cov2[2] = t[3] * w.jw[3] + t[4] * w.jw[4] + t[5] * w.jw[5];
    const L ad = w.cov2[0] + L(kLowPass), bd = w.cov2[1], cd = w.cov2[2] + L(kLowPass);
    w.det_dilated = ad * cd - bd * bd;
    mark(Or(Not(And(finite(w.cov2, 3), IsFinite(w.det_dilated))), Not(w.det_dilated > L(0))), true);
    w.rho = L(1);
    w.rho_clamped = Not(none);
    if (antialiased) {
        // Mip-Splatting Eq. 10: ρ = √(det Σ / det(Σ + 0.3 I)), bounded below.
        const L det = w.cov2[0] * w.cov2[2] - w.cov2[1] * w.cov2[1];
        const L ratio = det / w.det_dilated;
        const L min_ratio = L(kMinCompensation * kMinCompensation);
        w.rho_clamped = Not(ratio > min_ratio);
        w.rho = Sqrt(Select(w.rho_clamped, min_ratio, ratio));
    }
    const L inv_det = L(1) / w.det_dilated;
    w.a = cd * inv_det;
    w.b = -bd * inv_det;
    w.c = ad * inv_det;
    w.u = fx * w.p[0] * inv_z + L(cam.cx);
    w.v = fy * w.p[1] * inv_z + L(cam.cy);
    w.depth = z;
    const L mid = L(0.5) * (ad + cd);
    const L lambda = mid + Sqrt(Max(L(0.1), mid * mid - w.det_dilated));
    w.radius = Ceil(L(3) * Sqrt(lambda));
    const L splat_values[6] = {w.u, w.v, w.radius, w.a, w.b, w.c};
    mark(Not(finite(splat_values, 6)), true);
    w.opacity = L(1) / (L(1) + Exp(-g.logit));
    w.o_eff = w.opacity * w.rho;
    mark(Not(w.o_eff >= L(kMinAlpha)), false);

    // View-dependent colour: direction from the camera centre to the mean.
    for (int k = 0; k < 3; ++k) w.dir[k] = g.mean[k] - L(cam.center[k]);
    w.dir_len = Sqrt(w.dir[0] * w.dir[0] + w.dir[1] * w.dir[1] + w.dir[2] * w.dir[2]);
    for (int k = 0; k < 3; ++k) w.dir[k] = w.dir[k] / w.dir_len;
    ShEval<L>(degree, g.sh, w.dir, w.sh_out);
    for (int c = 0; c < 3; ++c) w.color[c] = Max(w.sh_out[c] + L(0.5), L(0));
}

// Where α = o·exp(power) ≥ 1/255 at all: q = dᵀ K d ≤ r2 = 2 ln(255 o), K the (float) conic, computed in
// double lanes LD. *r2m is that bound with a margin that covers the float rounding of the tile kernels'
// power, exp and α (so no pixel the kernels would keep is ever skipped; +Inf where the conic is degenerate),
// and the box half-widths are the ellipse's, widened by 1e-5 relative and 1e-3 px for the rounding of u ±
// half.
template <typename LD>
void TightHalfWidths(LD ka, LD kb, LD kc, LD r2, LD radius, LD* r2m_out, LD* half_x, LD* half_y) {
    const LD kdet = ka * kc - kb * kb;
    const LD sxx = kc / kdet, syy = ka / kdet;  // the (float) conic's inverse
    const LD cond = ka * sxx + kc * syy + LD(2) * Abs(kb) * Sqrt(sxx * syy);
    const LD r2m = r2 * (LD(1) + LD(1e-5) * cond) + LD(1e-4);
    const auto ok = And(And(And(kdet > LD(0), ka > LD(0)), kc > LD(0)), IsFinite(r2m));
    *r2m_out = Select(ok, r2m, LD(std::numeric_limits<double>::infinity()));
    *half_x = Select(ok, Min(radius, Sqrt(r2m * sxx) * LD(1 + 1e-5) + LD(1e-3)), radius);
    *half_y = Select(ok, Min(radius, Sqrt(r2m * syy) * LD(1 + 1e-5) + LD(1e-3)), radius);
}

// The pixel box {i : |i + 0.5 − u| ≤ half} clipped to the image, in floating point before any integer
// conversion, so a huge radius or a far-off mean cannot overflow the integers (INRIA #781). Returns the lanes
// whose box is empty.
template <typename L>
MaskOf<L> PixelBox(L u, L v, L half_x, L half_y, int width, int height, L box[4]) {
    const L fx0 = Ceil(u - half_x - L(0.5)), fx1 = Floor(u + half_x - L(0.5));
    const L fy0 = Ceil(v - half_y - L(0.5)), fy1 = Floor(v + half_y - L(0.5));
    const L w1 = L(width - 1), h1 = L(height - 1);
    const auto empty = Or(Or(Or(fx1 < L(0), fy1 < L(0)), Or(w1 < fx0, h1 < fy0)), Or(fx1 < fx0, fy1 < fy0));
    box[0] = Max(fx0, L(0));
    box[1] = Max(fy0, L(0));
    box[2] = Min(fx1, w1);
    box[3] = Min(fy1, h1);
    return empty;
}

// The transpose of ProjectLanes: dL/d(splat) (the kPairGrads sums of a Gaussian's pairs) → dL/d(parameter).
template <typename L, typename S>
void BackwardLanes(const LaneGaussians<L>& g, const CameraS<S>& cam, int degree, bool antialiased,
                   const LaneProjection<L>& w, const L* g2d, LaneGrads<L>* out) {
    const int k_count = (degree + 1) * (degree + 1);
    LaneGrads<L>& grads = *out;
    for (int k = 0; k < k_count * 3; ++k) grads.sh[k] = L(0);
    L g_mean[3] = {L(0), L(0), L(0)};
    L g_p[3] = {L(0), L(0), g2d[kGz]};

    // Colour: clamp, SH, then the normalised view direction.
    L g_sh_out[3];
    const L g_color[3] = {g2d[kGr], g2d[kGg], g2d[kGbl]};
    for (int c = 0; c < 3; ++c) g_sh_out[c] = Select(w.sh_out[c] + L(0.5) > L(0), g_color[c], L(0));
    L g_dir[3] = {L(0), L(0), L(0)};
    ShEvalVjp<L>(degree, g.sh, w.dir, g_sh_out, grads.sh, g_dir);
    const L dot = g_dir[0] * w.dir[0] + g_dir[1] * w.dir[1] + g_dir[2] * w.dir[2];
    for (int k = 0; k < 3; ++k) g_mean[k] += (g_dir[k] - w.dir[k] * dot) / w.dir_len;

    // Opacity: o_eff = sigmoid(logit)·ρ.
    grads.logit = g2d[kGo] * w.rho * w.opacity * (L(1) - w.opacity);
    const L g_rho = g2d[kGo] * w.opacity;

    // Conic = (Σ + 0.3 I)⁻¹: dΣ = −K G K with G the symmetric cotangent (off-diagonals halved).
    const L ga = g2d[kGa], gb = g2d[kGb] * L(0.5), gc = g2d[kGc];
    const L x00 = ga * w.a + gb * w.b, x01 = ga * w.b + gb * w.c;
    const L x10 = gb * w.a + gc * w.b, x11 = gb * w.b + gc * w.c;
    L g_cov_a = -(w.a * x00 + w.b * x10);
    L g_cov_b = L(-2) * (w.a * x01 + w.b * x11);
    L g_cov_c = -(w.b * x01 + w.c * x11);
    if (antialiased) {
        // ρ² = det Σ / det(Σ + 0.3 I) where not floored (no gradient where it is).
        const L g_ratio = Select(w.rho_clamped, L(0), g_rho * L(0.5) / w.rho);
        const L A = w.cov2[0], B = w.cov2[1], C = w.cov2[2];
        const L det = A * C - B * B, dd = w.det_dilated, inv_dd2 = L(1) / (dd * dd);
        g_cov_a += g_ratio * (C * dd - det * (C + L(kLowPass))) * inv_dd2;
        g_cov_c += g_ratio * (A * dd - det * (A + L(kLowPass))) * inv_dd2;
        g_cov_b += g_ratio * (L(-2) * B * dd + L(2) * B * det) * inv_dd2;
    }
    // Σ2 = M Σ3 Mᵀ with M = J W: dΣ3 = Mᵀ G2 M, dM = 2 G2 M Σ3.
    const L g2[4] = {g_cov_a, g_cov_b * L(0.5), g_cov_b * L(0.5), g_cov_c};
    L gm_t[6];  // G2 M (2×3)
    for (int r = 0; r < 2; ++r) {
        for (int c = 0; c < 3; ++c) gm_t[r * 3 + c] = g2[r * 2 + 0] * w.jw[c] + g2[r * 2 + 1] * w.jw[3 + c];
    }
    L g_cov3[9];
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) g_cov3[r * 3 + c] = w.jw[r] * gm_t[c] + w.jw[3 + r] * gm_t[3 + c];
    }
    L g_jw[6];
    for (int r = 0; r < 2; ++r) {
        for (int c = 0; c < 3; ++c) {
            g_jw[r * 3 + c] = L(2) * (gm_t[r * 3 + 0] * w.cov3[c] + gm_t[r * 3 + 1] * w.cov3[3 + c] +
                                      gm_t[r * 3 + 2] * w.cov3[6 + c]);
        }
    }
    // J W → J (row r of J W is Σ_k J[r][k] W[k][:]).
    const L r0 = L(cam.rot[0]), r1 = L(cam.rot[1]), r2 = L(cam.rot[2]), r3 = L(cam.rot[3]),
            r4 = L(cam.rot[4]);
    const L r5 = L(cam.rot[5]), r6 = L(cam.rot[6]), r7 = L(cam.rot[7]), r8 = L(cam.rot[8]);
    const L gj00 = g_jw[0] * r0 + g_jw[1] * r1 + g_jw[2] * r2;
    const L gj02 = g_jw[0] * r6 + g_jw[1] * r7 + g_jw[2] * r8;
    const L gj11 = g_jw[3] * r3 + g_jw[4] * r4 + g_jw[5] * r5;
    const L gj12 = g_jw[3] * r6 + g_jw[4] * r7 + g_jw[5] * r8;
    // J = [fx/z, 0, −fx r_x/z; 0, fy/z, −fy r_y/z] with r = x/z unless clamped (then a constant: no gradient
    // through the clamped coordinate).
    const L fx = L(cam.fx), fy = L(cam.fy);
    const L z = w.p[2], inv_z = L(1) / z, inv_z2 = inv_z * inv_z;
    g_p[2] += -fx * inv_z2 * gj00 - fy * inv_z2 * gj11;
    g_p[2] += Select(w.clamp_x, fx * w.rx * inv_z2 * gj02, L(2) * fx * w.p[0] * inv_z2 * inv_z * gj02);
    g_p[0] += Select(w.clamp_x, L(0), -fx * inv_z2 * gj02);
    g_p[2] += Select(w.clamp_y, fy * w.ry * inv_z2 * gj12, L(2) * fy * w.p[1] * inv_z2 * inv_z * gj12);
    g_p[1] += Select(w.clamp_y, L(0), -fy * inv_z2 * gj12);
    // Projection u = fx x/z + cx, v = fy y/z + cy.
    g_p[0] += fx * inv_z * g2d[kGu];
    g_p[1] += fy * inv_z * g2d[kGv];
    g_p[2] += -(fx * w.p[0] * g2d[kGu] + fy * w.p[1] * g2d[kGv]) * inv_z2;
    for (int k = 0; k < 3; ++k) {
        grads.mean[k] =
            g_mean[k] + (L(cam.rot[k]) * g_p[0] + L(cam.rot[3 + k]) * g_p[1] + L(cam.rot[6 + k]) * g_p[2]);
    }

    // Σ3 = Mq Mqᵀ, Mq = R(q) diag(s): dMq = 2 G3 Mq.
    L g_rq[9];
    L g_scale[3] = {L(0), L(0), L(0)};
    for (int r = 0; r < 3; ++r) {
        for (int k = 0; k < 3; ++k) {
            const L g_mq = L(2) * (g_cov3[r * 3 + 0] * w.mq[k] + g_cov3[r * 3 + 1] * w.mq[3 + k] +
                                   g_cov3[r * 3 + 2] * w.mq[6 + k]);
            g_scale[k] += g_mq * w.rq[r * 3 + k];
            g_rq[r * 3 + k] = g_mq * w.scale[k];
        }
    }
    for (int k = 0; k < 3; ++k) grads.log_scale[k] = g_scale[k] * w.scale[k];
    const L qw = w.qn[0], qx = w.qn[1], qy = w.qn[2], qz = w.qn[3];
    const L* G = g_rq;
    L g_qn[4];
    g_qn[0] = L(2) * (-qz * G[1] + qy * G[2] + qz * G[3] - qx * G[5] - qy * G[6] + qx * G[7]);
    g_qn[1] = L(2) * (qy * G[1] + qz * G[2] + qy * G[3] - L(2) * qx * G[4] - qw * G[5] + qz * G[6] +
                      qw * G[7] - L(2) * qx * G[8]);
    g_qn[2] = L(2) * (L(-2) * qy * G[0] + qx * G[1] + qw * G[2] + qx * G[3] + qz * G[5] - qw * G[6] +
                      qz * G[7] - L(2) * qy * G[8]);
    g_qn[3] = L(2) * (L(-2) * qz * G[0] - qw * G[1] + qx * G[2] + qw * G[3] - L(2) * qz * G[4] + qy * G[5] +
                      qx * G[6] + qy * G[7]);
    const L qdot = g_qn[0] * qw + g_qn[1] * qx + g_qn[2] * qy + g_qn[3] * qz;
    for (int k = 0; k < 4; ++k) grads.quat[k] = (g_qn[k] - w.qn[k] * qdot) / w.qnorm;
}

// ---- Drivers: gather lanes from the stored arrays, project or back-propagate, write per Gaussian. They need
// kLaneCount and TightBoxLanes (double-precision half-widths for a lane vector) from the including namespace.

// Lane l reads Gaussian idx[l] (callers repeat the last index to fill a partial vector). (Measured: staging
// through a lane-major buffer and loading whole vectors costs more instructions than these lane inserts.)
template <typename L, typename S>
void GatherLanes(const GaussiansT<S>& g, const int64_t* idx, int degree, LaneGaussians<L>* out) {
    const int k_stored = NumShCoeffs(g.sh_degree), k_eval = NumShCoeffs(degree);
    const S *means = g.means, *log_scales = g.log_scales, *quats = g.quats, *opacities = g.opacities;
    for (int l = 0; l < kLaneCount; ++l) {
        const int64_t i = idx[l];
        for (int k = 0; k < 3; ++k) {
            SetLane(&out->mean[k], l, means[i * 3 + k]);
            SetLane(&out->log_scale[k], l, log_scales[i * 3 + k]);
        }
        for (int k = 0; k < 4; ++k) SetLane(&out->quat[k], l, quats[i * 4 + k]);
        SetLane(&out->logit, l, opacities[i]);
        const S* coeffs = g.sh + i * k_stored * 3;
        for (int k = 0; k < k_eval * 3; ++k) SetLane(&out->sh[k], l, coeffs[k]);
    }
}

// Projects Gaussians [begin, end) into st->status and st->splats.
template <typename L, typename S>
void PreprocessLanes(const GaussiansT<S>& g, const CameraS<S>& cam, const ProjectOptions& options, int degree,
                     int64_t begin, int64_t end, StateT<S>* st) {
    const S near_plane = static_cast<S>(options.near_plane);
    for (int64_t i0 = begin; i0 < end; i0 += kLaneCount) {
        const int n = static_cast<int>(std::min<int64_t>(kLaneCount, end - i0));
        int64_t idx[kLaneCount];
        for (int l = 0; l < kLaneCount; ++l) idx[l] = i0 + std::min(l, n - 1);
        LaneGaussians<L> in;
        GatherLanes<L, S>(g, idx, degree, &in);
        LaneProjection<L> w;
        MaskOf<L> invalid, culled;
        ProjectLanes<L, S>(in, cam, degree, options.antialiased, near_plane, &w, &invalid, &culled);
        // (ln in S: its rounding, ~1e-7, is far inside the margin of TightHalfWidths)
        const L r2 = L(2) * Log(Max(L(255) * w.o_eff, L(1)));
        L r2m, half_x, half_y, box[4];
        TightBoxLanes(w.a, w.b, w.c, r2, w.radius, &r2m, &half_x, &half_y);
        const MaskOf<L> empty = PixelBox<L>(w.u, w.v, half_x, half_y, cam.width, cam.height, box);
        // Out through a lane-major buffer: one store per field vector, then each visible lane's record.
        enum { kU, kV, kA, kB, kC, kO, kR, kG, kBl, kZ, kR2, kX0, kY0, kX1, kY1, kOut };
        alignas(64) S buf[kOut][kLaneCount];
        const L fields[kOut] = {w.u,        w.v,     w.a, w.b,    w.c,    w.o_eff, w.color[0], w.color[1],
                                w.color[2], w.depth, r2m, box[0], box[1], box[2],  box[3]};
        for (int f = 0; f < kOut; ++f) StoreLanes(fields[f], buf[f]);
        for (int l = 0; l < n; ++l) {
            const int64_t i = i0 + l;
            const uint8_t status = LaneOf(invalid, l)                        ? kInvalid
                                   : (LaneOf(culled, l) || LaneOf(empty, l)) ? kCulled
                                                                             : kVisible;
            st->status[i] = status;
            if (status != kVisible) continue;
            Splat<S>& s = st->splats[i];
            s.u = buf[kU][l];
            s.v = buf[kV][l];
            s.a = buf[kA][l];
            s.b = buf[kB][l];
            s.c = buf[kC][l];
            s.opacity = buf[kO][l];
            s.color[0] = buf[kR][l];
            s.color[1] = buf[kG][l];
            s.color[2] = buf[kBl][l];
            s.depth = buf[kZ][l];
            s.r2 = buf[kR2][l];
            for (int k = 0; k < 4; ++k) s.box[k] = static_cast<int32_t>(buf[kX0 + k][l]);
        }
    }
}

// Chains the summed pair gradients of the visible Gaussians among [begin, end) (rank_grads: per depth rank,
// see BackwardGaussians) back to the parameters (+=). Index order keeps the parameter reads and gradient
// writes sequential; only the sums are reached through st.rank (one 40-byte record per Gaussian). Gaussians
// whose parameters no longer project as visible (changed since the forward pass) get nothing.
template <typename L, typename S>
void BackwardIndices(const GaussiansT<S>& g, const CameraS<S>& cam, const ProjectOptions& options,
                     const StateT<S>& st, const S* rank_grads, const uint8_t* rank_has, int64_t begin,
                     int64_t end, GradsT<S>* grads) {
    const int degree = st.sh_degree;
    const int k_stored = NumShCoeffs(g.sh_degree), k_eval = NumShCoeffs(degree);
    const S near_plane = static_cast<S>(options.near_plane);
    for (int64_t i0 = begin; i0 < end; i0 += kLaneCount) {
        const int n = static_cast<int>(std::min<int64_t>(kLaneCount, end - i0));
        L g2d[kPairGrads];
        for (auto& x : g2d) x = L(0);
        bool has[kLaneCount] = {};
        bool any = false;
        int64_t idx[kLaneCount];
        for (int l = 0; l < kLaneCount; ++l) {
            idx[l] = i0 + std::min(l, n - 1);
            if (l >= n || st.status[idx[l]] != kVisible) continue;
            const int64_t r = st.rank[idx[l]];
            if (!rank_has[r]) continue;
            has[l] = any = true;
            const S* sums = rank_grads + r * kPairGrads;
            for (int k = 0; k < kPairGrads; ++k) SetLane(&g2d[k], l, sums[k]);
        }
        if (!any) continue;
        LaneGaussians<L> in;
        GatherLanes<L, S>(g, idx, degree, &in);
        LaneProjection<L> w;
        MaskOf<L> invalid, culled;
        ProjectLanes<L, S>(in, cam, degree, options.antialiased, near_plane, &w, &invalid, &culled);
        L box[4];  // the square 3σ box: a superset of the forward's tight one
        const MaskOf<L> empty = PixelBox<L>(w.u, w.v, w.radius, w.radius, cam.width, cam.height, box);
        LaneGrads<L> out;
        BackwardLanes<L, S>(in, cam, degree, options.antialiased, w, g2d, &out);
        for (int l = 0; l < n; ++l) {
            if (!has[l] || LaneOf(invalid, l) || LaneOf(culled, l) || LaneOf(empty, l)) continue;
            const int64_t i = idx[l];
            for (int k = 0; k < 3; ++k) {
                grads->means[i * 3 + k] += LaneOf(out.mean[k], l);
                grads->log_scales[i * 3 + k] += LaneOf(out.log_scale[k], l);
            }
            for (int k = 0; k < 4; ++k) grads->quats[i * 4 + k] += LaneOf(out.quat[k], l);
            grads->opacities[i] += LaneOf(out.logit, l);
            S* g_sh = grads->sh.data() + i * k_stored * 3;
            for (int k = 0; k < k_eval * 3; ++k) g_sh[k] += LaneOf(out.sh[k], l);
        }
    }
}
