// Float tile kernels on GCC/Clang vector extensions, GH_LANES floats per vector (included by kernels.inc once
// per ISA level: 4 lanes in the baseline build, 8 in the AVX2 one, 16 in the AVX-512 one; picked at run time
// by tiles.cpp). Same arithmetic as the generic scalar loops in tiles.cpp (the double instantiation).
//
// A vector covers a block of 4×(GH_LANES/4) pixels (4×1 baseline, 4×2 AVX2, 4×4 AVX-512): body Gaussians are
// small (a (tile, Gaussian) pair covers ≈ 17 pixels at 100 K @ 512²), and square-ish blocks waste fewer lanes
// on them than rows of GH_LANES pixels (lane occupancy in docs/splat.md).
// NOLINT(build/header_guard): meant for multiple inclusion.

typedef float V8 __attribute__((vector_size(GH_LANES * 4)));
typedef int32_t I8 __attribute__((vector_size(GH_LANES * 4)));
constexpr int kVec = GH_LANES;

inline V8 Splat8(float x) { return V8{} + x; }
// x where the mask lane is set, else +0 (one AND; `m ? x : 0` compiles to compares and a blend).
inline V8 Keep(V8 x, I8 m) { return (V8)((I8)x & m); }
inline I8 Splat8i(int32_t x) { return I8{} + x; }

// x < y ? x : y and x > y ? x : y as single min/max instructions on x86 (the same result for every input,
// NaN included: minps/maxps return the second operand unless the comparison holds). The plain selects are the
// portable form (a compare and a bit select on NEON); on x86 GCC turns them into minps/maxps only where the
// operands are not constants (objdump of the AVX-512 build: vcmpltps + vblendmps in ExpNonPositive8), hence
// the builtins there.
#if defined(__x86_64__) && GH_LANES == 16
// (all 16 lanes, the current rounding mode: _mm512_min_ps without its undefined pass-through operand)
inline V8 Min8(V8 x, V8 y) { return __builtin_ia32_minps512_mask(x, y, x, 0xffff, 4); }
inline V8 Max8(V8 x, V8 y) { return __builtin_ia32_maxps512_mask(x, y, x, 0xffff, 4); }
#elif defined(__x86_64__) && GH_LANES == 8
inline V8 Min8(V8 x, V8 y) { return __builtin_ia32_minps256(x, y); }
inline V8 Max8(V8 x, V8 y) { return __builtin_ia32_maxps256(x, y); }
#elif defined(__x86_64__) && GH_LANES == 4
inline V8 Min8(V8 x, V8 y) { return __builtin_ia32_minps(x, y); }
inline V8 Max8(V8 x, V8 y) { return __builtin_ia32_maxps(x, y); }
#else
inline V8 Min8(V8 x, V8 y) { return x < y ? x : y; }
inline V8 Max8(V8 x, V8 y) { return x > y ? x : y; }
#endif

// True when any lane is non-zero (an OR of the vector's 64-bit words: no horizontal lane loop).
inline bool AnyLane(I8 v) {
    uint64_t words[kVec / 2];
    std::memcpy(words, &v, sizeof(v));
    uint64_t any = 0;
    for (int w = 0; w < kVec / 2; ++w) any |= words[w];
    return any != 0;
}

// exp for x ≤ 0 (the compositing range; rel. error ≈ 1e-7), clamped with single min/max instructions.
inline V8 ExpNonPositive8(V8 x) {
    x = Max8(Splat8(-87.f), x);  // x < −87 ? −87 : x
    x = Min8(x, Splat8(0.f));    // x < 0 ? x : 0
    return lanes::ExpClamped(x);
}

// Block geometry: kBlockW × kBlockH pixels per vector, lane l at (l % kBlockW, l / kBlockW).
constexpr int kBlockW = 4;
constexpr int kBlockH = kVec / kBlockW;
constexpr int kBlocksX = kTileSize / kBlockW;
constexpr int kBlocksY = kTileSize / kBlockH;
constexpr int kTileBlocks = kBlocksX * kBlocksY;
static_assert(kBlockH >= 1 && kTileSize % kBlockH == 0, "block height");

// Pixel-centre coordinates and tile-local indices of every lane of the tile's block columns and block rows.
struct TileLanes {
    V8 px[kBlocksX], py[kBlocksY];  // pixel centres (x + 0.5, y + 0.5)
    I8 lx[kBlocksX], ly[kBlocksY];  // tile-local pixel column / row
    TileLanes(int x0, int y0) {
        for (int l = 0; l < kVec; ++l) {
            for (int bx = 0; bx < kBlocksX; ++bx) {
                lx[bx][l] = bx * kBlockW + l % kBlockW;
                px[bx][l] = float(x0 + lx[bx][l]) + 0.5f;
            }
            for (int by = 0; by < kBlocksY; ++by) {
                ly[by][l] = by * kBlockH + l / kBlockW;
                py[by][l] = float(y0 + ly[by][l]) + 0.5f;
            }
        }
    }
};

// The Gaussian's exponent at a block, written once for the forward and the backward kernel: the two must
// agree bit for bit on which pixels pass the α tests. c_dy2 = −½ c dy², b_dy = b dy (per block row).
inline V8 Power(V8 dx, float a, V8 c_dy2, V8 b_dy) { return -0.5f * a * dx * dx + c_dy2 - b_dy * dx; }

// Per-pair constants for the exact per-row extent of the ellipse q = dᵀ K d ≤ r2 (Splat::r2): in row dy the
// pixels with q ≤ r2 have dx ∈ (−b dy ± √(a r2 − det dy²))/a. Computed in double from the float conic; r2
// carries the margin for the kernels' float rounding and ±1e-3 px covers this computation's own, so a pixel
// outside the range has α < 1/255 in the kernels too and skipping it changes nothing. Only worth its square
// roots for boxes wider than two blocks (small boxes are evaluated whole).
struct RowExtent {
    bool bounded = false;
    double ar2 = 0, det = 0, inv_a = 0, nb_a = 0, base = 0;
    RowExtent(const Splat<float>& s, int x0, bool wanted) {
        if (!wanted) return;
        const double a = s.a, b = s.b, c = s.c;
        det = a * c - b * b;
        bounded = std::isfinite(s.r2) && det > 0 && a > 0;
        ar2 = a * static_cast<double>(s.r2);
        inv_a = 1.0 / a;
        nb_a = -b * inv_a;
        base = static_cast<double>(s.u) - x0 - 0.5;  // local x of the pixel whose centre is at dx = 0
    }
    // Widens [*lo, *hi] (tile-local x) by row dy's range within [lx0, lx1].
    inline void AddRow(float dy, int lx0, int lx1, int* lo, int* hi) const {
        const double d = dy;
        const double disc = ar2 - det * d * d;
        if (disc < 0) return;
        const double h = std::sqrt(disc) * inv_a * (1 + 1e-5) + 1e-3, xc = base + nb_a * d;
        const int r0 = std::max(lx0, static_cast<int>(std::ceil(std::max(xc - h, -1.0))));
        const int r1 = std::min(lx1, static_cast<int>(std::floor(std::min(xc + h, double(kTileSize)))));
        if (r0 > r1) return;
        *lo = std::min(*lo, r0);
        *hi = std::max(*hi, r1);
    }
};

// The pair's box ∩ tile in tile-local pixels and in blocks.
struct PairBox {
    int lx0, lx1, ly0, ly1, bx0, bx1, by0, by1;
    PairBox(const Splat<float>& s, int x0, int y0) {
        lx0 = std::max(s.box[0] - x0, 0);
        lx1 = std::min(s.box[2] - x0, kTileSize - 1);
        ly0 = std::max(s.box[1] - y0, 0);
        ly1 = std::min(s.box[3] - y0, kTileSize - 1);
        bx0 = lx0 / kBlockW;
        bx1 = lx1 / kBlockW;
        by0 = ly0 / kBlockH;
        by1 = ly1 / kBlockH;
    }
};

// Narrows the block columns [*b0, *b1] of block row `by` to the ellipse's rows; false when all are empty.
inline bool BlockRowColumns(const RowExtent& extent, const PairBox& box, const TileLanes& lanes, int by,
                            float v, int* b0, int* b1) {
    *b0 = box.bx0;
    *b1 = box.bx1;
    if (!extent.bounded) return true;
    int lo = kTileSize, hi = -1;
    for (int r = 0; r < kBlockH; ++r) {
        const int ly = by * kBlockH + r;
        if (ly < box.ly0 || ly > box.ly1) continue;
        extent.AddRow(lanes.py[by][r * kBlockW] - v, box.lx0, box.lx1, &lo, &hi);
    }
    if (lo > hi) return false;
    *b0 = lo / kBlockW;
    *b1 = hi / kBlockW;
    return true;
}

// kState: keep T_final, Σw, D and the last contributor for the backward pass; kDepth: the depth images or the
// state need D and Σw. A forward-only rgb render (a viewer, gsrender without EXR) carries neither.
template <bool kState, bool kDepth>
void ForwardTileT(int tile, const float background[3], StateT<float>* st, ImagesT<float>* out) {
    constexpr bool kSums = kState || kDepth;
    const int tx = tile % st->tiles_x, ty = tile / st->tiles_x;
    const int x0 = tx * kTileSize, y0 = ty * kTileSize;
    const int tw = std::min(kTileSize, st->width - x0), th = std::min(kTileSize, st->height - y0);
    V8 trans[kTileBlocks], cr[kTileBlocks], cg[kTileBlocks], cb[kTileBlocks], dep[kTileBlocks],
        wsum[kTileBlocks];
    I8 live[kTileBlocks], last[kTileBlocks];
    const TileLanes lanes(x0, y0);
    int live_count = 0;
    const I8 vtw = Splat8i(tw), vth = Splat8i(th);
    for (int by = 0; by < kBlocksY; ++by) {
        for (int bx = 0; bx < kBlocksX; ++bx) {
            const int k = by * kBlocksX + bx;
            trans[k] = Splat8(1.f);
            cr[k] = cg[k] = cb[k] = dep[k] = wsum[k] = Splat8(0.f);
            last[k] = Splat8i(0);
            live[k] = (lanes.lx[bx] < vtw) & (lanes.ly[by] < vth);
            for (int l = 0; l < kVec; ++l) live_count += live[k][l] != 0;
        }
    }
    const int64_t begin = st->tile_offsets[tile], end = st->tile_offsets[tile + 1];
    const V8 min_alpha = Splat8(float(kMinAlpha)), max_alpha = Splat8(float(kMaxAlpha));
    const V8 min_t = Splat8(float(kMinTransmittance)), zero = Splat8(0.f), one = Splat8(1.f);
    const Splat<float>* splats = st->splats.data();
    const int32_t* entries = st->tile_entries.data();
    for (int64_t e = begin; e < end && live_count > 0; ++e) {
        if (e + 4 < end) __builtin_prefetch(splats + entries[e + 4]);
        const Splat<float>& s = splats[entries[e]];
        const PairBox box(s, x0, y0);
        const RowExtent extent(s, x0, /*wanted=*/box.bx1 - box.bx0 >= 3);
        const I8 index = Splat8i(static_cast<int32_t>(e - begin + 1));
        const float u = s.u, v = s.v, a = s.a, b = s.b, c = s.c, o = s.opacity;
        const float col_r = s.color[0], col_g = s.color[1], col_b = s.color[2], z = s.depth;
        const I8 vy0 = Splat8i(box.ly0), vy1 = Splat8i(box.ly1);
        I8 in_cols[kBlocksX];  // the box's columns, per block column (computed once per pair)
        for (int bx = box.bx0; bx <= box.bx1; ++bx) {
            in_cols[bx] = (lanes.lx[bx] >= Splat8i(box.lx0)) & (lanes.lx[bx] <= Splat8i(box.lx1));
        }
        I8 stopped = Splat8i(0);
        for (int by = box.by0; by <= box.by1; ++by) {
            int b0, b1;
            if (!BlockRowColumns(extent, box, lanes, by, v, &b0, &b1)) continue;
            const V8 dy = lanes.py[by] - v;
            const V8 c_dy2 = -0.5f * c * dy * dy, b_dy = b * dy;
            const I8 in_rows = (lanes.ly[by] >= vy0) & (lanes.ly[by] <= vy1);
            for (int bx = b0; bx <= b1; ++bx) {
                const int k = by * kBlocksX + bx;
                const V8 dx = lanes.px[bx] - u;
                const V8 power = Power(dx, a, c_dy2, b_dy);
                const V8 g = o * ExpNonPositive8(power);
                const V8 alpha = Min8(g, max_alpha);
                const I8 in_box = in_rows & in_cols[bx];
                const I8 ok = in_box & live[k] & (power <= zero) & (alpha >= min_alpha);
                const V8 t = trans[k];
                const V8 next_t = t * (one - alpha);
                const I8 stop = ok & (next_t < min_t);
                const I8 use = ok & ~stop;
                const V8 weight = Keep(alpha * t, use);
                cr[k] += weight * col_r;
                cg[k] += weight * col_g;
                cb[k] += weight * col_b;
                if constexpr (kSums) {
                    dep[k] += weight * z;
                    wsum[k] += weight;
                }
                trans[k] = use ? next_t : t;
                if constexpr (kState) last[k] = use ? index : last[k];
                live[k] &= ~stop;
                stopped -= stop;  // masks are −1: counts the lanes that stopped
            }
        }
        if (AnyLane(stopped)) {  // each pixel stops once: the lane sum only then
            for (int l = 0; l < kVec; ++l) live_count -= stopped[l];
        }
    }
    // The state keeps the registers as they are (its layout is this kernel pair's own); the images are
    // written row by row, kBlockW pixels at a time, rgb interleaved by shuffles.
    if constexpr (kState) {
        const size_t base = static_cast<size_t>(tile) * kTileSize * kTileSize;
        std::memcpy(st->final_t.data() + base, trans, sizeof(trans));
        std::memcpy(st->weight_sum.data() + base, wsum, sizeof(wsum));
        std::memcpy(st->depth.data() + base, dep, sizeof(dep));
        std::memcpy(st->last.data() + base, last, sizeof(last));
    }
    typedef float V4 __attribute__((vector_size(16)));
    constexpr bool depth_out = kDepth;
    float* const rgb_out = out->rgb.data();
    float* const alpha_out = out->alpha.data();
    float* const depth_out_p = out->depth.data();
    float* const ed_out = out->depth_expected.data();
    const int width = st->width;
    const V8 bg_r = Splat8(background[0]), bg_g = Splat8(background[1]), bg_b = Splat8(background[2]);
    for (int k = 0; k < kTileBlocks; ++k) {
        const int bx = k % kBlocksX, by = k / kBlocksX;
        const int xl = bx * kBlockW;
        if (xl >= tw || by * kBlockH >= th) continue;
        const V8 t = trans[k];
        const V8 r = cr[k] + t * bg_r, g = cg[k] + t * bg_g, bl = cb[k] + t * bg_b;
        const V8 alpha = one - t;
        alignas(32) float rs[kVec], gs[kVec], bs[kVec], as[kVec], ds[kVec], es[kVec];
        std::memcpy(rs, &r, sizeof(r));
        std::memcpy(gs, &g, sizeof(g));
        std::memcpy(bs, &bl, sizeof(bl));
        std::memcpy(as, &alpha, sizeof(alpha));
        if constexpr (kDepth) {
            const V8 ed = wsum[k] > zero ? dep[k] / wsum[k] : zero;
            std::memcpy(ds, &dep[k], sizeof(V8));
            std::memcpy(es, &ed, sizeof(ed));
        }
        const int n = std::min(kBlockW, tw - xl);
        for (int row = 0; row < kBlockH; ++row) {
            const int y = by * kBlockH + row;
            if (y >= th) break;
            const int l0 = row * kBlockW;
            const size_t pix = static_cast<size_t>(y0 + y) * width + (x0 + xl);
            if (n == kBlockW) {  // constant sizes: plain vector stores
                V4 r4, g4, b4;
                std::memcpy(&r4, rs + l0, 16);
                std::memcpy(&g4, gs + l0, 16);
                std::memcpy(&b4, bs + l0, 16);
                const V4 rg = __builtin_shufflevector(r4, g4, 0, 4, 1, 5);   // r0 g0 r1 g1
                const V4 gb = __builtin_shufflevector(g4, b4, 1, 5, 2, 6);   // g1 b1 g2 b2
                const V4 rg3 = __builtin_shufflevector(r4, g4, 3, 7, 3, 7);  // r3 g3 . .
                const V4 o0 = __builtin_shufflevector(rg, b4, 0, 1, 4, 2);   // r0 g0 b0 r1
                const V4 o1 = __builtin_shufflevector(gb, r4, 0, 1, 6, 2);   // g1 b1 r2 g2
                const V4 o2 = __builtin_shufflevector(b4, rg3, 2, 4, 5, 3);  // b2 r3 g3 b3
                std::memcpy(rgb_out + pix * 3, &o0, 16);
                std::memcpy(rgb_out + pix * 3 + 4, &o1, 16);
                std::memcpy(rgb_out + pix * 3 + 8, &o2, 16);
                std::memcpy(alpha_out + pix, as + l0, 16);
                if (depth_out) {
                    std::memcpy(depth_out_p + pix, ds + l0, 16);
                    std::memcpy(ed_out + pix, es + l0, 16);
                }
                continue;
            }
            for (int l = 0; l < n; ++l) {
                rgb_out[(pix + l) * 3 + 0] = rs[l0 + l];
                rgb_out[(pix + l) * 3 + 1] = gs[l0 + l];
                rgb_out[(pix + l) * 3 + 2] = bs[l0 + l];
                alpha_out[pix + l] = as[l0 + l];
                if (depth_out) {
                    depth_out_p[pix + l] = ds[l0 + l];
                    ed_out[pix + l] = es[l0 + l];
                }
            }
        }
    }
}

void ForwardTileF(int tile, const float background[3], bool write_state, StateT<float>* st,
                  ImagesT<float>* out) {
    const bool depth = !out->depth.empty();
    if (write_state) {
        return depth ? ForwardTileT<true, true>(tile, background, st, out)
                     : ForwardTileT<true, false>(tile, background, st, out);
    }
    return depth ? ForwardTileT<false, true>(tile, background, st, out)
                 : ForwardTileT<false, false>(tile, background, st, out);
}

// Sums of each of the kPairGrads accumulators over its lanes, written to dst[0..kPairGrads). Halves are
// folded first, then groups of four 4-lane vectors are transposed and added (a fixed order: deterministic).
inline void ReduceAccumulators(const V8 acc[kPairGrads], float* dst) {
    typedef float V4 __attribute__((vector_size(16)));
    V4 h[12];
    for (int k = 0; k < kPairGrads; ++k) {
#if GH_LANES == 16
        typedef float V8h __attribute__((vector_size(32)));
        const V8h e = __builtin_shufflevector(acc[k], acc[k], 0, 1, 2, 3, 4, 5, 6, 7) +
                      __builtin_shufflevector(acc[k], acc[k], 8, 9, 10, 11, 12, 13, 14, 15);
        h[k] = __builtin_shufflevector(e, e, 0, 1, 2, 3) + __builtin_shufflevector(e, e, 4, 5, 6, 7);
#elif GH_LANES == 8
        h[k] = __builtin_shufflevector(acc[k], acc[k], 0, 1, 2, 3) +
               __builtin_shufflevector(acc[k], acc[k], 4, 5, 6, 7);
#else
        h[k] = acc[k];
#endif
    }
    for (int k = kPairGrads; k < 12; ++k) h[k] = V4{};
    for (int g = 0; g < 3; ++g) {
        const V4 a = h[4 * g], b = h[4 * g + 1], c = h[4 * g + 2], d = h[4 * g + 3];
        const V4 ab = __builtin_shufflevector(a, b, 0, 4, 2, 6) + __builtin_shufflevector(a, b, 1, 5, 3, 7);
        const V4 cd = __builtin_shufflevector(c, d, 0, 4, 2, 6) + __builtin_shufflevector(c, d, 1, 5, 3, 7);
        const V4 sum =
            __builtin_shufflevector(ab, cd, 0, 1, 4, 5) + __builtin_shufflevector(ab, cd, 2, 3, 6, 7);
        for (int l = 0; l < 4 && 4 * g + l < kPairGrads; ++l) dst[4 * g + l] = sum[l];
    }
}

void BackwardTileF(int tile, const float background[3], const StateT<float>& st,
                   const GradImagesT<float>& grad_out, float* pair_grads) {
    const int tx = tile % st.tiles_x, ty = tile / st.tiles_x;
    const int x0 = tx * kTileSize, y0 = ty * kTileSize;
    const int tw = std::min(kTileSize, st.width - x0), th = std::min(kTileSize, st.height - y0);
    V8 trans[kTileBlocks], q[kTileBlocks], gr[kTileBlocks], gg[kTileBlocks], gb[kTileBlocks], gd[kTileBlocks];
    I8 last[kTileBlocks];
    const size_t base = static_cast<size_t>(tile) * kTileSize * kTileSize;
    std::memcpy(trans, st.final_t.data() + base, sizeof(trans));
    std::memcpy(last, st.last.data() + base, sizeof(last));
    const float* const wsum = st.weight_sum.data() + base;
    const float* const depth = st.depth.data() + base;
    for (int k = 0; k < kTileBlocks; ++k) q[k] = gr[k] = gg[k] = gb[k] = gd[k] = Splat8(0.f);
    int32_t max_last = 0;
    for (int y = 0; y < th; ++y) {
        for (int x = 0; x < tw; ++x) {
            const int k = (y / kBlockH) * kBlocksX + x / kBlockW, l = (y % kBlockH) * kBlockW + x % kBlockW;
            const int sp = k * kVec + l;
            const size_t pix = static_cast<size_t>(y0 + y) * st.width + (x0 + x);
            const float t_final = trans[k][l];
            const float g_r = grad_out.rgb ? grad_out.rgb[pix * 3 + 0] : 0.f;
            const float g_g = grad_out.rgb ? grad_out.rgb[pix * 3 + 1] : 0.f;
            const float g_b = grad_out.rgb ? grad_out.rgb[pix * 3 + 2] : 0.f;
            float g_alpha = grad_out.alpha ? grad_out.alpha[pix] : 0.f;
            float g_depth = grad_out.depth ? grad_out.depth[pix] : 0.f;
            if (grad_out.depth_expected && wsum[sp] > 0.f) {
                const float g_ed = grad_out.depth_expected[pix];
                const float ed = depth[sp] / wsum[sp];
                g_depth += g_ed / wsum[sp];
                g_alpha -= g_ed * ed / wsum[sp];
            }
            q[k][l] = t_final * (g_r * background[0] + g_g * background[1] + g_b * background[2] - g_alpha);
            gr[k][l] = g_r;
            gg[k][l] = g_g;
            gb[k][l] = g_b;
            gd[k][l] = g_depth;
            max_last = std::max(max_last, last[k][l]);
        }
    }
    const TileLanes lanes(x0, y0);
    const int64_t begin = st.tile_offsets[tile];
    const V8 min_alpha = Splat8(float(kMinAlpha)), max_alpha = Splat8(float(kMaxAlpha));
    const V8 zero = Splat8(0.f), one = Splat8(1.f);
    const Splat<float>* splats = st.splats.data();
    const int32_t* entries = st.tile_entries.data();
    // Slots are pair-major (StateT::entry_pairs): each Gaussian's pairs end up side by side for the
    // reduction. Pairs behind every pixel's last contributor get zeros.
    const int64_t* const entry_pairs = st.entry_pairs.data();
    for (int64_t e = begin + max_last; e < st.tile_offsets[tile + 1]; ++e) {
        std::fill_n(pair_grads + entry_pairs[e] * kPairGrads, kPairGrads, 0.f);
    }
    for (int64_t e = begin + max_last - 1; e >= begin; --e) {
        if (e - 4 >= begin) __builtin_prefetch(splats + entries[e - 4]);
        const Splat<float>& s = splats[entries[e]];
        const PairBox box(s, x0, y0);
        const RowExtent extent(s, x0, /*wanted=*/box.bx1 - box.bx0 >= 3);
        const I8 index = Splat8i(static_cast<int32_t>(e - begin));
        const float u = s.u, v = s.v, a = s.a, b = s.b, c = s.c, o = s.opacity;
        const float col_r = s.color[0], col_g = s.color[1], col_b = s.color[2], z = s.depth;
        const I8 vy0 = Splat8i(box.ly0), vy1 = Splat8i(box.ly1);
        I8 in_cols[kBlocksX];  // the box's columns, per block column (computed once per pair)
        for (int bx = box.bx0; bx <= box.bx1; ++bx) {
            in_cols[bx] = (lanes.lx[bx] >= Splat8i(box.lx0)) & (lanes.lx[bx] <= Splat8i(box.lx1));
        }
        V8 acc[kPairGrads];
        for (auto& x : acc) x = zero;
        for (int by = box.by0; by <= box.by1; ++by) {
            int b0, b1;
            if (!BlockRowColumns(extent, box, lanes, by, v, &b0, &b1)) continue;
            const V8 dy = lanes.py[by] - v;
            const V8 c_dy2 = -0.5f * c * dy * dy, b_dy = b * dy;
            const I8 in_rows = (lanes.ly[by] >= vy0) & (lanes.ly[by] <= vy1);
            // dL/d(u, v, conic) need Σ gp·{1, dx, dx²} only, with dy fixed per lane in a block row: three
            // moments in the loop (fewer registers and FMAs than five accumulators), folded in after it.
            V8 m0 = zero, m1 = zero, m2 = zero;
            for (int bx = b0; bx <= b1; ++bx) {
                const int k = by * kBlocksX + bx;
                const V8 dx = lanes.px[bx] - u;
                const V8 power = Power(dx, a, c_dy2, b_dy);
                const V8 gauss = ExpNonPositive8(power);
                const V8 raw_alpha = o * gauss;
                const V8 alpha = Min8(raw_alpha, max_alpha);
                const I8 in_box = in_rows & in_cols[bx];
                const I8 use = in_box & (index < last[k]) & (power <= zero) & (alpha >= min_alpha);
                const V8 inv_one_minus = one / (one - alpha);
                const V8 t_here = trans[k] * inv_one_minus;
                const V8 weight = alpha * t_here;
                const V8 g_weight = gr[k] * col_r + gg[k] * col_g + gb[k] * col_b + gd[k] * z;
                const V8 g_alpha = t_here * g_weight - q[k] * inv_one_minus;
                const V8 g_alpha_raw = Keep(g_alpha, raw_alpha <= max_alpha);
                const V8 g_power = Keep(g_alpha_raw * alpha, use);
                const V8 w_used = Keep(weight, use);
                acc[kGr] += w_used * gr[k];
                acc[kGg] += w_used * gg[k];
                acc[kGbl] += w_used * gb[k];
                acc[kGz] += w_used * gd[k];
                acc[kGo] += Keep(g_alpha_raw * gauss, use);
                const V8 gp_dx = g_power * dx;
                m0 += g_power;
                m1 += gp_dx;
                m2 += gp_dx * dx;
                q[k] += w_used * g_weight;
                trans[k] = use ? t_here : trans[k];
            }
            // power = −½ a dx² − ½ c dy² − b dx dy: ∂/∂u = a dx + b dy, ∂/∂v = c dy + b dx, ∂/∂a = −½ dx²,
            // ∂/∂b = −dx dy, ∂/∂c = −½ dy² (dx = x − u, dy = y − v).
            acc[kGu] += a * m1 + b_dy * m0;
            acc[kGv] += c * dy * m0 + b * m1;
            acc[kGa] += -0.5f * m2;
            acc[kGb] += -dy * m1;
            acc[kGc] += -0.5f * dy * dy * m0;
        }
        ReduceAccumulators(acc, pair_grads + entry_pairs[e] * kPairGrads);
    }
}
