// Binning: visible Gaussians sorted front to back (radix sort of the depth bits), then a counting sort into
// 16×16 tiles. The output does not depend on the thread count.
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

namespace {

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


// Visible Gaussians sorted front to back, then a two-level counting sort into tiles. The scatter runs over
// fixed chunks of the depth order; the output does not depend on the chunking or the thread count.
}  // namespace

template <typename S>
void BinTiles(StateT<S>* st) {
    const int64_t n = st->count;
    st->order.clear();
    st->order.reserve(static_cast<size_t>(n));
    std::vector<uint32_t> keys;
    keys.reserve(static_cast<size_t>(n));
    for (int64_t i = 0; i < n; ++i) {
        if (st->status[i] == kVisible) {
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

template void BinTiles<float>(StateT<float>*);
template void BinTiles<double>(StateT<double>*);

}  // namespace gh::splat::internal
