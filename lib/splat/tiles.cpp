// Tile loops: front-to-back compositing (3DGS Eq. 3) and the back-to-front per-pair partial derivatives. The
// scalar templates serve the double instantiation; float runs the vector kernels of tile_kernels.inc
// (built per ISA level by kernels.inc).
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>

#include "simd/isa.h"
#include "splat/rasterize_internal.h"
#include "splat/sh.h"

namespace gh::splat::internal {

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
        const Splat<S>& s = st->splats[st->tile_entries[e]];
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
            if (!out->depth.empty()) {
                out->depth[pix] = dep[p];
                out->depth_expected[pix] = wsum[p] > S(0) ? dep[p] / wsum[p] : S(0);
            }
            if (!write_state) continue;
            const size_t q = static_cast<size_t>(tile) * kPixels + p;  // the state's tile-major layout
            st->final_t[q] = trans[p];
            st->weight_sum[q] = wsum[p];
            st->depth[q] = dep[p];
            st->last[q] = static_cast<int32_t>(last[p]);
        }
    }
}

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
        const size_t sp = static_cast<size_t>(tile) * kPixels + p;  // the state's tile-major layout
        const S t_final = st.final_t[sp];
        const S g_r = has_rgb ? grad_out.rgb[pix * 3 + 0] : S(0);
        const S g_g = has_rgb ? grad_out.rgb[pix * 3 + 1] : S(0);
        const S g_b = has_rgb ? grad_out.rgb[pix * 3 + 2] : S(0);
        S g_alpha = has_alpha ? grad_out.alpha[pix] : S(0);
        S g_depth = has_d ? grad_out.depth[pix] : S(0);
        if (has_ed && st.weight_sum[sp] > S(0)) {
            // ED = D / Σw and Σw = 1 − T_final: dED/dD = 1/Σw, dED/dΣw = −ED/Σw (an alpha-like term).
            const S g_ed = grad_out.depth_expected[pix];
            const S ed = st.depth[sp] / st.weight_sum[sp];
            g_depth += g_ed / st.weight_sum[sp];
            g_alpha -= g_ed * ed / st.weight_sum[sp];
        }
        trans[p] = t_final;
        q[p] = t_final * (g_r * background[0] + g_g * background[1] + g_b * background[2] - g_alpha);
        gr[p] = g_r;
        gg[p] = g_g;
        gb[p] = g_b;
        gd[p] = g_depth;
        last[p] = st.last[sp];
        max_last = std::max(max_last, last[p]);
    }
    alignas(64) S lane_x[kTileSize];
    for (int l = 0; l < kTileSize; ++l) lane_x[l] = S(x0 + l) + S(0.5);
    const int64_t begin = st.tile_offsets[tile];
    const S min_alpha = S(kMinAlpha), max_alpha = S(kMaxAlpha);
    alignas(64) S acc[kPairGrads][kLanes];
    // Pairs behind every pixel's last contributor get zeros (slots are pair-major: see StateT::entry_pairs).
    for (int64_t e = begin + max_last; e < st.tile_offsets[tile + 1]; ++e) {
        std::fill_n(pair_grads + st.entry_pairs[e] * kPairGrads, kPairGrads, S(0));
    }
    for (int64_t e = begin + max_last - 1; e >= begin; --e) {
        const Splat<S>& s = st.splats[st.tile_entries[e]];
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
                    const bool use =
                        lx >= lx0 && lx <= lx1 && index < last[p] && power <= S(0) && alpha >= min_alpha;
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
        S* dst = pair_grads + st.entry_pairs[e] * kPairGrads;
        for (int k = 0; k < kPairGrads; ++k) {
            S sum = 0;
            for (int l = 0; l < kLanes; ++l) sum += acc[k][l];
            dst[k] = sum;
        }
    }
}

// Float tiles run the vector kernels of the library's ISA level (kernels.inc; the level is read once).
template <>
void ForwardTile<float>(int tile, const float background[3], bool write_state, StateT<float>* st,
                        ImagesT<float>* out) {
    switch (simd::ActiveIsa()) {
#if defined(__x86_64__)
        case simd::Isa::kAvx512:
            return avx512::ForwardTileF(tile, background, write_state, st, out);
        case simd::Isa::kAvx2:
            return avx2::ForwardTileF(tile, background, write_state, st, out);
#endif
        default:
            return baseline::ForwardTileF(tile, background, write_state, st, out);
    }
}

template <>
void BackwardTile<float>(int tile, const float background[3], const StateT<float>& st,
                         const GradImagesT<float>& grad_out, float* pair_grads) {
    switch (simd::ActiveIsa()) {
#if defined(__x86_64__)
        case simd::Isa::kAvx512:
            return avx512::BackwardTileF(tile, background, st, grad_out, pair_grads);
        case simd::Isa::kAvx2:
            return avx2::BackwardTileF(tile, background, st, grad_out, pair_grads);
#endif
        default:
            return baseline::BackwardTileF(tile, background, st, grad_out, pair_grads);
    }
}

template void ForwardTile<double>(int, const double[3], bool, StateT<double>*, ImagesT<double>*);
template void BackwardTile<double>(int, const double[3], const StateT<double>&, const GradImagesT<double>&,
                                   double*);

}  // namespace gh::splat::internal
