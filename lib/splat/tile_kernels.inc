// Float tile kernels on GCC/Clang vector extensions, GH_LANES floats per vector (included by rasterize.cpp
// twice: 4 lanes for baseline SSE2, 8 lanes inside `#pragma GCC target("avx2,fma")`, picked at run time).
// Same arithmetic as the generic scalar loops in rasterize.cpp, which serve the double instantiation.
// NOLINT(build/header_guard): meant for multiple inclusion.

typedef float V8 __attribute__((vector_size(GH_LANES * 4)));
typedef int32_t I8 __attribute__((vector_size(GH_LANES * 4)));
constexpr int kVec = GH_LANES;

inline V8 Splat8(float x) { return V8{} + x; }

// x < y ? x : y and x > y ? x : y as single min/max instructions (the same result for every input, NaN
// included: minps/maxps return the second operand unless the comparison holds).
#if GH_LANES == 8
inline V8 Min8(V8 x, V8 y) { return __builtin_ia32_minps256(x, y); }
inline V8 Max8(V8 x, V8 y) { return __builtin_ia32_maxps256(x, y); }
#else
inline V8 Min8(V8 x, V8 y) { return __builtin_ia32_minps(x, y); }
inline V8 Max8(V8 x, V8 y) { return __builtin_ia32_maxps(x, y); }
#endif
inline I8 Splat8i(int32_t x) { return I8{} + x; }

// ExpNonPositive on 8 lanes.
inline V8 ExpNonPositive8(V8 x) {
    const V8 lo = Splat8(-87.f), zero = Splat8(0.f);
    x = Max8(lo, x);    // x < lo ? lo : x
    x = Min8(x, zero);  // x < 0 ? x : 0
    const float magic = 12582912.f;
    const V8 n = (x * 1.44269504088896341f + magic) - magic;
    V8 r = x - n * 0.693359375f;
    r = r - n * -2.12194440e-4f;
    V8 p = Splat8(1.9875691500e-4f);
    p = p * r + 1.3981999507e-3f;
    p = p * r + 8.3334519073e-3f;
    p = p * r + 4.1665795894e-2f;
    p = p * r + 1.6666665459e-1f;
    p = p * r + 5.0000001201e-1f;
    p = p * r * r + r + 1.f;
    const I8 bits = (__builtin_convertvector(n, I8) + 127) << 23;
    return p * (V8)bits;  // a bit cast between same-size vector types
}

inline float HorizontalSum(V8 v) {
    float sum = 0;
    for (int l = 0; l < kVec; ++l) sum += v[l];
    return sum;
}

// Per-pair constants for the exact per-row extent of the ellipse q = dᵀ K d ≤ r2 (Splat::r2): in row dy the
// pixels with q ≤ r2 have dx ∈ (−b dy ± √(a r2 − det dy²))/a. Computed in double from the float conic; r2
// carries the margin for the kernels' float rounding and ±1e-3 px covers this computation's own, so a pixel
// outside the range has α < 1/255 in the kernels too and skipping it changes nothing.
struct RowExtent {
    bool bounded;
    double ar2, det, inv_a, nb_a, base;
    RowExtent(const Splat<float>& s, int x0) {
        const double a = s.a, b = s.b, c = s.c;
        det = a * c - b * b;
        bounded = std::isfinite(s.r2) && det > 0 && a > 0;
        ar2 = a * static_cast<double>(s.r2);
        inv_a = 1.0 / a;
        nb_a = -b * inv_a;
        base = static_cast<double>(s.u) - x0 - 0.5;  // local x of the pixel whose centre is at dx = 0
    }
    // Narrows [*rx0, *rx1] (tile-local x) to row dy; false when the row is empty.
    inline bool Row(float dy, int* rx0, int* rx1) const {
        if (!bounded) return true;
        const double d = dy;
        const double disc = ar2 - det * d * d;
        if (disc < 0) return false;
        const double h = std::sqrt(disc) * inv_a * (1 + 1e-5) + 1e-3, xc = base + nb_a * d;
        const double lo = std::ceil(std::max(xc - h, -1.0)), hi = std::floor(std::min(xc + h, double(kTileSize)));
        *rx0 = std::max(*rx0, static_cast<int>(lo));
        *rx1 = std::min(*rx1, static_cast<int>(hi));
        return *rx0 <= *rx1;
    }
};

constexpr int kChunksPerRow = kTileSize / kVec;
constexpr int kTileChunks = kTileSize * kChunksPerRow;

void ForwardTileF(int tile, const float background[3], bool write_state, StateT<float>* st, ImagesT<float>* out) {
    const int tx = tile % st->tiles_x, ty = tile / st->tiles_x;
    const int x0 = tx * kTileSize, y0 = ty * kTileSize;
    const int tw = std::min(kTileSize, st->width - x0), th = std::min(kTileSize, st->height - y0);
    V8 trans[kTileChunks], cr[kTileChunks], cg[kTileChunks], cb[kTileChunks], dep[kTileChunks], wsum[kTileChunks];
    I8 live[kTileChunks], last[kTileChunks];
    V8 lane_x[kChunksPerRow];
    I8 lane_i[kChunksPerRow];
    for (int k = 0; k < kChunksPerRow; ++k) {
        for (int l = 0; l < kVec; ++l) {
            lane_x[k][l] = float(x0 + k * kVec + l) + 0.5f;
            lane_i[k][l] = k * kVec + l;
        }
    }
    int live_count = 0;
    for (int k = 0; k < kTileChunks; ++k) {
        trans[k] = Splat8(1.f);
        cr[k] = cg[k] = cb[k] = dep[k] = wsum[k] = Splat8(0.f);
        last[k] = Splat8i(0);
        const int y = k / kChunksPerRow;
        live[k] = (lane_i[k % kChunksPerRow] < tw) & Splat8i(y < th ? -1 : 0);
        for (int l = 0; l < kVec; ++l) live_count += live[k][l] != 0;
    }
    const int64_t begin = st->tile_offsets[tile], end = st->tile_offsets[tile + 1];
    const V8 min_alpha = Splat8(float(kMinAlpha)), max_alpha = Splat8(float(kMaxAlpha));
    const V8 min_t = Splat8(float(kMinTransmittance)), zero = Splat8(0.f), one = Splat8(1.f);
    const Splat<float>* sorted = st->sorted.data();
    const int32_t* entries = st->tile_entries.data();
    for (int64_t e = begin; e < end && live_count > 0; ++e) {
        if (e + 4 < end) __builtin_prefetch(sorted + entries[e + 4]);
        const Splat<float>& s = sorted[entries[e]];
        const int lx0 = std::max(s.box[0] - x0, 0), lx1 = std::min(s.box[2] - x0, kTileSize - 1);
        const int ly0 = std::max(s.box[1] - y0, 0), ly1 = std::min(s.box[3] - y0, kTileSize - 1);
        const RowExtent extent(s, x0);
        const I8 index = Splat8i(static_cast<int32_t>(e - begin + 1));
        const float u = s.u, v = s.v, a = s.a, b = s.b, c = s.c, o = s.opacity;
        const float col_r = s.color[0], col_g = s.color[1], col_b = s.color[2], z = s.depth;
        I8 stopped = Splat8i(0);
        for (int y = ly0; y <= ly1; ++y) {
            const float dy = float(y0 + y) + 0.5f - v;
            int rx0 = lx0, rx1 = lx1;
            if (!extent.Row(dy, &rx0, &rx1)) continue;
            const float c_dy2 = -0.5f * c * dy * dy;
            const I8 vx0 = Splat8i(rx0), vx1 = Splat8i(rx1);
            for (int chunk = rx0 / kVec; chunk <= rx1 / kVec; ++chunk) {
                const int k = y * kChunksPerRow + chunk;
                const V8 dx = lane_x[chunk] - u;
                const V8 power = -0.5f * a * dx * dx + c_dy2 - b * dx * dy;
                const V8 g = o * ExpNonPositive8(power);
                const V8 alpha = Min8(g, max_alpha);
                const I8 in_row = (lane_i[chunk] >= vx0) & (lane_i[chunk] <= vx1);
                const I8 ok = in_row & live[k] & (power <= zero) & (alpha >= min_alpha);
                const V8 t = trans[k];
                const V8 next_t = t * (one - alpha);
                const I8 stop = ok & (next_t < min_t);
                const I8 use = ok & ~stop;
                const V8 weight = use ? alpha * t : zero;
                cr[k] += weight * col_r;
                cg[k] += weight * col_g;
                cb[k] += weight * col_b;
                dep[k] += weight * z;
                wsum[k] += weight;
                trans[k] = use ? next_t : t;
                last[k] = use ? index : last[k];
                live[k] &= ~stop;
                stopped -= stop;
            }
        }
        for (int l = 0; l < kVec; ++l) live_count -= stopped[l];
    }
    // Write-out, a chunk of kVec pixels at a time (rgb interleaved through a small buffer).
    const V8 bg_r = Splat8(background[0]), bg_g = Splat8(background[1]), bg_b = Splat8(background[2]);
    for (int y = 0; y < th; ++y) {
        for (int chunk = 0; chunk * kVec < tw; ++chunk) {
            const int k = y * kChunksPerRow + chunk;
            const int n = std::min(kVec, tw - chunk * kVec);
            const size_t pix = static_cast<size_t>(y0 + y) * st->width + (x0 + chunk * kVec);
            const V8 t = trans[k];
            const V8 r = cr[k] + t * bg_r, g = cg[k] + t * bg_g, b = cb[k] + t * bg_b;
            const V8 alpha = one - t;
            const V8 ed = wsum[k] > zero ? dep[k] / wsum[k] : zero;
            float rgb[3 * kVec];
            for (int l = 0; l < kVec; ++l) {
                rgb[3 * l + 0] = r[l];
                rgb[3 * l + 1] = g[l];
                rgb[3 * l + 2] = b[l];
            }
            if (n == kVec) {  // constant sizes: plain vector stores (a variable-size memcpy becomes rep movs)
                std::memcpy(out->rgb.data() + pix * 3, rgb, sizeof(rgb));
                std::memcpy(out->alpha.data() + pix, &alpha, sizeof(V8));
                std::memcpy(out->depth.data() + pix, &dep[k], sizeof(V8));
                std::memcpy(out->depth_expected.data() + pix, &ed, sizeof(V8));
                if (write_state) {
                    std::memcpy(st->final_t.data() + pix, &t, sizeof(V8));
                    std::memcpy(st->weight_sum.data() + pix, &wsum[k], sizeof(V8));
                    std::memcpy(st->depth_expected.data() + pix, &ed, sizeof(V8));
                    std::memcpy(st->last.data() + pix, &last[k], sizeof(I8));
                }
                continue;
            }
            for (int l = 0; l < n; ++l) {
                for (int ch = 0; ch < 3; ++ch) out->rgb[(pix + l) * 3 + ch] = rgb[3 * l + ch];
                out->alpha[pix + l] = alpha[l];
                out->depth[pix + l] = dep[k][l];
                out->depth_expected[pix + l] = ed[l];
                if (write_state) {
                    st->final_t[pix + l] = t[l];
                    st->weight_sum[pix + l] = wsum[k][l];
                    st->depth_expected[pix + l] = ed[l];
                    st->last[pix + l] = last[k][l];
                }
            }
        }
    }
}

void BackwardTileF(int tile, const float background[3], const StateT<float>& st, const GradImagesT<float>& grad_out,
                   float* pair_grads) {
    const int tx = tile % st.tiles_x, ty = tile / st.tiles_x;
    const int x0 = tx * kTileSize, y0 = ty * kTileSize;
    const int tw = std::min(kTileSize, st.width - x0), th = std::min(kTileSize, st.height - y0);
    V8 trans[kTileChunks], q[kTileChunks], gr[kTileChunks], gg[kTileChunks], gb[kTileChunks], gd[kTileChunks];
    I8 last[kTileChunks];
    int32_t max_last = 0;
    for (int k = 0; k < kTileChunks; ++k) {
        trans[k] = Splat8(1.f);
        q[k] = gr[k] = gg[k] = gb[k] = gd[k] = Splat8(0.f);
        last[k] = Splat8i(0);
    }
    for (int y = 0; y < th; ++y) {
        for (int x = 0; x < tw; ++x) {
            const int k = y * kChunksPerRow + x / kVec, l = x % kVec;
            const size_t pix = static_cast<size_t>(y0 + y) * st.width + (x0 + x);
            const float t_final = st.final_t[pix];
            const float g_r = grad_out.rgb ? grad_out.rgb[pix * 3 + 0] : 0.f;
            const float g_g = grad_out.rgb ? grad_out.rgb[pix * 3 + 1] : 0.f;
            const float g_b = grad_out.rgb ? grad_out.rgb[pix * 3 + 2] : 0.f;
            float g_alpha = grad_out.alpha ? grad_out.alpha[pix] : 0.f;
            float g_depth = grad_out.depth ? grad_out.depth[pix] : 0.f;
            if (grad_out.depth_expected && st.weight_sum[pix] > 0.f) {
                const float g_ed = grad_out.depth_expected[pix];
                g_depth += g_ed / st.weight_sum[pix];
                g_alpha -= g_ed * st.depth_expected[pix] / st.weight_sum[pix];
            }
            trans[k][l] = t_final;
            q[k][l] = t_final * (g_r * background[0] + g_g * background[1] + g_b * background[2] - g_alpha);
            gr[k][l] = g_r;
            gg[k][l] = g_g;
            gb[k][l] = g_b;
            gd[k][l] = g_depth;
            last[k][l] = st.last[pix];
            max_last = std::max(max_last, st.last[pix]);
        }
    }
    V8 lane_x[kChunksPerRow];
    I8 lane_i[kChunksPerRow];
    for (int k = 0; k < kChunksPerRow; ++k) {
        for (int l = 0; l < kVec; ++l) {
            lane_x[k][l] = float(x0 + k * kVec + l) + 0.5f;
            lane_i[k][l] = k * kVec + l;
        }
    }
    const int64_t begin = st.tile_offsets[tile];
    const V8 min_alpha = Splat8(float(kMinAlpha)), max_alpha = Splat8(float(kMaxAlpha));
    const V8 zero = Splat8(0.f), one = Splat8(1.f);
    const Splat<float>* sorted = st.sorted.data();
    const int32_t* entries = st.tile_entries.data();
    std::fill(pair_grads + (begin + max_last) * kPairGrads, pair_grads + st.tile_offsets[tile + 1] * kPairGrads,
              0.f);  // pairs behind every pixel's last contributor
    for (int64_t e = begin + max_last - 1; e >= begin; --e) {
        if (e - 4 >= begin) __builtin_prefetch(sorted + entries[e - 4]);
        const Splat<float>& s = sorted[entries[e]];
        const int lx0 = std::max(s.box[0] - x0, 0), lx1 = std::min(s.box[2] - x0, kTileSize - 1);
        const int ly0 = std::max(s.box[1] - y0, 0), ly1 = std::min(s.box[3] - y0, kTileSize - 1);
        const RowExtent extent(s, x0);
        const I8 index = Splat8i(static_cast<int32_t>(e - begin));
        const float u = s.u, v = s.v, a = s.a, b = s.b, c = s.c, o = s.opacity;
        const float col_r = s.color[0], col_g = s.color[1], col_b = s.color[2], z = s.depth;
        V8 acc[kPairGrads];
        for (auto& x : acc) x = zero;
        for (int y = ly0; y <= ly1; ++y) {
            const float dy = float(y0 + y) + 0.5f - v;
            int rx0 = lx0, rx1 = lx1;
            if (!extent.Row(dy, &rx0, &rx1)) continue;
            const float c_dy2 = -0.5f * c * dy * dy;
            const I8 vx0 = Splat8i(rx0), vx1 = Splat8i(rx1);
            for (int chunk = rx0 / kVec; chunk <= rx1 / kVec; ++chunk) {
                const int k = y * kChunksPerRow + chunk;
                const V8 dx = lane_x[chunk] - u;
                const V8 power = -0.5f * a * dx * dx + c_dy2 - b * dx * dy;
                const V8 gauss = ExpNonPositive8(power);
                const V8 raw_alpha = o * gauss;
                const V8 alpha = Min8(raw_alpha, max_alpha);
                const I8 in_row = (lane_i[chunk] >= vx0) & (lane_i[chunk] <= vx1);
                const I8 use = in_row & (index < last[k]) & (power <= zero) & (alpha >= min_alpha);
                const V8 one_minus = one - alpha;
                const V8 t_here = trans[k] / one_minus;
                const V8 weight = alpha * t_here;
                const V8 g_weight = gr[k] * col_r + gg[k] * col_g + gb[k] * col_b + gd[k] * z;
                const V8 g_alpha = t_here * g_weight - q[k] / one_minus;
                const V8 g_alpha_raw = raw_alpha <= max_alpha ? g_alpha : zero;
                const V8 g_power = use ? g_alpha_raw * alpha : zero;
                const V8 w_used = use ? weight : zero;
                acc[kGr] += w_used * gr[k];
                acc[kGg] += w_used * gg[k];
                acc[kGbl] += w_used * gb[k];
                acc[kGz] += w_used * gd[k];
                acc[kGo] += use ? g_alpha_raw * gauss : zero;
                acc[kGu] += g_power * (a * dx + b * dy);
                acc[kGv] += g_power * (c * dy + b * dx);
                acc[kGa] += -0.5f * g_power * dx * dx;
                acc[kGb] += -g_power * dx * dy;
                acc[kGc] += (-0.5f * dy * dy) * g_power;
                q[k] += w_used * g_weight;
                trans[k] = use ? t_here : trans[k];
            }
        }
        float* dst = pair_grads + e * kPairGrads;
        for (int k = 0; k < kPairGrads; ++k) dst[k] = HorizontalSum(acc[k]);
    }
}

