#include "splat/sh.h"

namespace gh::splat {

#include "splat/sh_basis.inc"

template <typename T>
void ShBasis(int degree, const T dir[3], T* basis) {
    sh_detail::BasisAndGrad<T>(degree, dir, basis, nullptr);
}

template <typename T>
void EvalSh(int degree, const T* coeffs, const T dir[3], T out[3]) {
    ShEval<T>(degree, coeffs, dir, out);
}

template <typename T>
void EvalShVjp(int degree, const T* coeffs, const T dir[3], const T g_out[3], T* g_coeffs, T g_dir[3]) {
    ShEvalVjp<T>(degree, coeffs, dir, g_out, g_coeffs, g_dir);
}

template void ShBasis<float>(int, const float[3], float*);
template void ShBasis<double>(int, const double[3], double*);
template void EvalSh<float>(int, const float*, const float[3], float[3]);
template void EvalSh<double>(int, const double*, const double[3], double[3]);
template void EvalShVjp<float>(int, const float*, const float[3], const float[3], float*, float[3]);
template void EvalShVjp<double>(int, const double*, const double[3], const double[3], double*, double[3]);

}  // namespace gh::splat
