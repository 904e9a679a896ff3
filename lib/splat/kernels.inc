// One ISA level's float kernels: the tile loops (tile_kernels.inc) and, unless GH_SPLAT_PROJECT is 0, the
// projection and its transpose (project_lanes.inc), on GCC/Clang vector extensions of GH_LANES floats.
// Included by kernels_{baseline,avx2,avx512}.cpp with GH_SPLAT_ISA (the namespace), GH_LANES and
// GH_SPLAT_PROJECT set; those files alone get the vector flags (cmake/GhIsa.cmake), so this includes no Eigen
// (kernel_types.h, sh.h). Declarations: kernel_types.h.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#if defined(__aarch64__)
#include <arm_neon.h>  // vsqrtq: GCC has no element-wise sqrt for generic vectors
#endif

#include "splat/kernel_types.h"
#include "splat/sh.h"

namespace gh::splat::internal::GH_SPLAT_ISA {

#include "splat/lanes_vec.inc"
#include "splat/tile_kernels.inc"

#if GH_SPLAT_PROJECT
#include "splat/sh_basis.inc"
// (after the SH basis, whose templates it calls)
#include "splat/project_lanes.inc"

// The vector lane types' tight box: in double lanes, the float vector's two halves in turn.
inline void TightBoxLanes(F a, F b, F c, F r2, F radius, F* r2m, F* half_x, F* half_y) {
    D m[2], hx[2], hy[2];
    TightHalfWidths<D>(LowD(a), LowD(b), LowD(c), LowD(r2), LowD(radius), &m[0], &hx[0], &hy[0]);
    TightHalfWidths<D>(HighD(a), HighD(b), HighD(c), HighD(r2), HighD(radius), &m[1], &hx[1], &hy[1]);
    *r2m = JoinF(m[0], m[1]);
    *half_x = JoinF(hx[0], hx[1]);
    *half_y = JoinF(hy[0], hy[1]);
}

void PreprocessRangeF(const GaussiansT<float>& g, const CameraS<float>& cam, const ProjectOptions& options,
                      int degree, int64_t begin, int64_t end, StateT<float>* st) {
    PreprocessLanes<F, float>(g, cam, options, degree, begin, end, st);
}

void BackwardRangeF(const GaussiansT<float>& g, const CameraS<float>& cam, const ProjectOptions& options,
                    const StateT<float>& st, const float* rank_grads, const uint8_t* rank_has, int64_t begin,
                    int64_t end, GradsT<float>* grads) {
    BackwardIndices<F, float>(g, cam, options, st, rank_grads, rank_has, begin, end, grads);
}
#endif

}  // namespace gh::splat::internal::GH_SPLAT_ISA
