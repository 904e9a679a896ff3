// Binning: visible Gaussians sorted front to back (radix sort of the depth bits), then a counting sort into
// 16×16 tiles. The output does not depend on the thread count.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>

#include "splat/rasterize_internal.h"
#include "splat/sh.h"

namespace gh::splat::internal {

namespace {

// Work is split into a fixed number of chunks (not by thread count), so every result below is the same on any
// machine; TBB only decides which thread runs which chunk.
constexpr int kChunks = 32;
constexpr int kSortChunks = 8;  // fewer for the sort: its serial offset pass is digits × chunks long

inline int64_t ChunkBegin(int64_t n, int chunk, int chunks = kChunks) { return n * chunk / chunks; }

// Stable LSD radix sort of 32-bit keys carrying 32-bit values. Only the bits in which the keys differ are
// sorted (keys − min, in as few passes of ≤ 12-bit digits as that range needs: a body's depths span a factor
// of ~2, so 23 bits in 2 passes instead of 32 in 3). Each pass counts digits per chunk in parallel, turns the
// (digit, chunk) counts into offsets in that order, and scatters the chunks in parallel: stable, so ties keep
// their (index) order, and independent of the thread count.
void RadixSort(uint32_t min_key, uint32_t max_key, std::vector<uint32_t>* keys, std::vector<int32_t>* values,
               std::vector<uint32_t>* keys_tmp, std::vector<int32_t>* values_tmp) {
    const int64_t n = static_cast<int64_t>(keys->size());
    const uint32_t range = max_key - min_key;
    int bits = 0;
    while (bits < 32 && (range >> bits) != 0) ++bits;
    if (n < 2 || bits == 0) return;  // already in (index) order
    const int passes = (bits + 11) / 12, digit_bits = (bits + passes - 1) / passes;
    const int buckets = 1 << digit_bits;
    keys_tmp->resize(static_cast<size_t>(n));
    values_tmp->resize(static_cast<size_t>(n));
    std::vector<int64_t> count(static_cast<size_t>(kSortChunks) * buckets);
    for (int pass = 0; pass < passes; ++pass) {
        const int shift = pass * digit_bits;
        const uint32_t mask = static_cast<uint32_t>(buckets - 1);
        const uint32_t* k_in = keys->data();
        const int32_t* v_in = values->data();
        uint32_t* k_out = keys_tmp->data();
        int32_t* v_out = values_tmp->data();
        auto digit = [k_in, min_key, shift, mask](int64_t i) {
            return ((k_in[i] - min_key) >> shift) & mask;
        };
        tbb::parallel_for(0, kSortChunks, [&](int chunk) {
            int64_t* c = count.data() + static_cast<size_t>(chunk) * buckets;
            std::fill(c, c + buckets, 0);
            const int64_t i0 = ChunkBegin(n, chunk, kSortChunks), i1 = ChunkBegin(n, chunk + 1, kSortChunks);
            for (int64_t i = i0; i < i1; ++i) ++c[digit(i)];
        });
        int64_t run = 0;
        for (int d = 0; d < buckets; ++d) {
            for (int chunk = 0; chunk < kSortChunks; ++chunk) {
                int64_t& c = count[static_cast<size_t>(chunk) * buckets + d];
                const int64_t here = c;
                c = run;
                run += here;
            }
        }
        tbb::parallel_for(0, kSortChunks, [&](int chunk) {
            int64_t* c = count.data() + static_cast<size_t>(chunk) * buckets;
            const int64_t i0 = ChunkBegin(n, chunk, kSortChunks), i1 = ChunkBegin(n, chunk + 1, kSortChunks);
            for (int64_t i = i0; i < i1; ++i) {
                const int64_t dst = c[digit(i)]++;
                k_out[dst] = k_in[i];
                v_out[dst] = v_in[i];
            }
        });
        keys->swap(*keys_tmp);
        values->swap(*values_tmp);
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

}  // namespace

// Visible Gaussians sorted front to back, then a two-level counting sort into tiles. The scatter runs over
// fixed chunks of the depth order; the output does not depend on the chunking or the thread count.
template <typename S>
void BinTiles(StateT<S>* st) {
    const int64_t n = st->count;
    // Visible Gaussians in index order with their depth keys: count per chunk, offsets, fill (parallel).
    std::array<int64_t, kChunks + 1> start{};
    std::array<uint32_t, kChunks> lo, hi;
    // (Raw pointers and loop bounds in locals throughout: through the lambdas' references the compiler cannot
    // tell that the counters written in a loop do not alias its bounds, and recomputes them per iteration.)
    const uint8_t* const status = st->status.data();
    const Splat<S>* const splats = st->splats.data();
    tbb::parallel_for(0, kChunks, [&](int chunk) {
        int64_t visible = 0;
        uint32_t k_lo = ~0u, k_hi = 0;
        const int64_t i0 = ChunkBegin(n, chunk), i1 = ChunkBegin(n, chunk + 1);
        for (int64_t i = i0; i < i1; ++i) {
            if (status[i] != kVisible) continue;
            ++visible;
            const uint32_t key = DepthKey(static_cast<double>(splats[i].depth));
            k_lo = std::min(k_lo, key);
            k_hi = std::max(k_hi, key);
        }
        start[chunk + 1] = visible;
        lo[chunk] = k_lo;
        hi[chunk] = k_hi;
    });
    uint32_t min_key = ~0u, max_key = 0;
    for (int chunk = 0; chunk < kChunks; ++chunk) {
        start[chunk + 1] += start[chunk];
        min_key = std::min(min_key, lo[chunk]);
        max_key = std::max(max_key, hi[chunk]);
    }
    st->order.resize(static_cast<size_t>(start[kChunks]));
    st->sort_keys.resize(static_cast<size_t>(start[kChunks]));
    tbb::parallel_for(0, kChunks, [&](int chunk) {
        int64_t out = start[chunk];
        int32_t* const order = st->order.data();
        uint32_t* const keys = st->sort_keys.data();
        const int64_t i0 = ChunkBegin(n, chunk), i1 = ChunkBegin(n, chunk + 1);
        for (int64_t i = i0; i < i1; ++i) {
            if (status[i] != kVisible) continue;
            order[out] = static_cast<int32_t>(i);
            keys[out++] = DepthKey(static_cast<double>(splats[i].depth));
        }
    });
    RadixSort(min_key, max_key, &st->sort_keys, &st->order, &st->sort_keys_tmp, &st->sort_values_tmp);
    const int64_t m = static_cast<int64_t>(st->order.size());
    const int tiles_x = st->tiles_x, num_tiles = st->tiles_x * st->tiles_y;
    st->pair_offsets.resize(static_cast<size_t>(m) + 1);
    st->rank.resize(static_cast<size_t>(n));            // read only where status == kVisible: not filled
    st->tile_rects.resize(static_cast<size_t>(n) * 4);  // likewise
    st->pair_offsets[0] = 0;
    // Tile rectangles in index order (sequential reads of the records), then per depth rank the tile count
    // and the rank itself (reads 16-byte rectangles rather than 64-byte records; the tile loops read the
    // records by Gaussian index, so they are never copied into depth order).
    {
        int32_t* const rects = st->tile_rects.data();
        tbb::parallel_for(0, kChunks, [&](int chunk) {
            const int64_t i0 = ChunkBegin(n, chunk), i1 = ChunkBegin(n, chunk + 1);
            for (int64_t i = i0; i < i1; ++i) {
                if (status[i] != kVisible) continue;
                const int32_t* box = splats[i].box;  // non-negative: a shift divides
                for (int k = 0; k < 4; ++k) rects[i * 4 + k] = box[k] / kTileSize;
            }
        });
        const int32_t* const order = st->order.data();
        int32_t* const rank = st->rank.data();
        int64_t* const offsets = st->pair_offsets.data();
        st->ranked_rects.resize(static_cast<size_t>(m) * 4);
        int32_t* const ranked = st->ranked_rects.data();
        tbb::parallel_for(tbb::blocked_range<int64_t>(0, m, 4096),
                          [&](const tbb::blocked_range<int64_t>& range) {
                              for (int64_t r = range.begin(); r < range.end(); ++r) {
                                  const int32_t i = order[r];
                                  rank[i] = static_cast<int32_t>(r);
                                  const int32_t* rect = rects + int64_t(i) * 4;
                                  for (int k = 0; k < 4; ++k)
                                      ranked[r * 4 + k] = rect[k];  // for the two passes below
                                  offsets[r + 1] = int64_t(rect[2] - rect[0] + 1) * (rect[3] - rect[1] + 1);
                              }
                          });
    }
    for (int64_t r = 0; r < m; ++r) st->pair_offsets[r + 1] += st->pair_offsets[r];
    const int64_t num_pairs = st->pair_offsets[m];
    const int64_t chunk_size = (m + kChunks - 1) / kChunks;
    st->tile_cursor.assign(static_cast<size_t>(kChunks) * num_tiles, 0);
    const int32_t* const rects = st->ranked_rects.data();  // depth order: read sequentially
    const int64_t* const offsets = st->pair_offsets.data();
    const int32_t* const order = st->order.data();
    auto for_chunk_tiles = [rects, offsets, chunk_size, m, tiles_x](int chunk, auto&& visit) {
        const int64_t r0 = chunk * chunk_size, r1 = std::min(m, r0 + chunk_size);
        for (int64_t r = r0; r < r1; ++r) {
            const int32_t* rect = rects + r * 4;
            const int tx0 = rect[0], ty0 = rect[1], tx1 = rect[2], ty1 = rect[3];
            int64_t pair = offsets[r];
            for (int ty = ty0; ty <= ty1; ++ty) {
                for (int tx = tx0; tx <= tx1; ++tx) visit(r, pair++, ty * tiles_x + tx);
            }
        }
    };
    tbb::parallel_for(0, kChunks, [&](int chunk) {
        int64_t* counts = st->tile_cursor.data() + static_cast<size_t>(chunk) * num_tiles;
        for_chunk_tiles(chunk, [counts](int64_t, int64_t, int tile) { ++counts[tile]; });
    });
    st->tile_offsets.assign(static_cast<size_t>(num_tiles) + 1, 0);
    int64_t run = 0;
    for (int t = 0; t < num_tiles; ++t) {
        st->tile_offsets[t] = run;
        for (int chunk = 0; chunk < kChunks; ++chunk) {
            int64_t& c = st->tile_cursor[static_cast<size_t>(chunk) * num_tiles + t];
            const int64_t here = c;
            c = run;
            run += here;
        }
    }
    st->tile_offsets[num_tiles] = run;
    st->tile_entries.resize(static_cast<size_t>(num_pairs));
    st->entry_pairs.resize(static_cast<size_t>(num_pairs));
    tbb::parallel_for(0, kChunks, [&](int chunk) {
        int64_t* cur = st->tile_cursor.data() + static_cast<size_t>(chunk) * num_tiles;
        int32_t* const tile_entries = st->tile_entries.data();
        int64_t* const entry_pairs = st->entry_pairs.data();
        for_chunk_tiles(chunk, [cur, tile_entries, entry_pairs, order](int64_t r, int64_t pair, int tile) {
            const int64_t e = cur[tile]++;
            tile_entries[e] = order[r];
            entry_pairs[e] = pair;
        });
    });
}

template void BinTiles<float>(StateT<float>*);
template void BinTiles<double>(StateT<double>*);

}  // namespace gh::splat::internal
