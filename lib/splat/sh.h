// Real spherical harmonics up to degree 3 in the 3DGS basis (INRIA / gsplat constants, DESIGN.md §4): the
// Cartesian polynomials of a unit direction, ordered m = −l…l per degree, with the Condon–Shortley phase.
#pragma once

namespace gh::splat {

constexpr int NumShCoeffs(int degree) { return (degree + 1) * (degree + 1); }

// Basis values Y_k(d), k < NumShCoeffs(degree), for a direction d (assumed unit; not normalised here).
template <typename T>
void ShBasis(int degree, const T dir[3], T* basis);

// out[c] = Σ_k Y_k(d) coeffs[k*3 + c] (coefficient-major, RGB interleaved).
template <typename T>
void EvalSh(int degree, const T* coeffs, const T dir[3], T out[3]);

// Vector–Jacobian product of EvalSh for the cotangent g_out: g_coeffs[k*3 + c] += Y_k g_out[c] (may be null)
// and g_dir += Σ_{k,c} coeffs[k*3 + c] g_out[c] ∂Y_k/∂d, the gradient of the polynomials (no projection onto
// the sphere; the caller chains through its own normalisation).
template <typename T>
void EvalShVjp(int degree, const T* coeffs, const T dir[3], const T g_out[3], T* g_coeffs, T g_dir[3]);

}  // namespace gh::splat
