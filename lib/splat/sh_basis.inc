// Real SH basis up to degree 3 (3DGS constants), its gradient, evaluation and VJP as lane-generic templates:
// sh.cpp instantiates them for float and double, the preprocessing kernels for their vector lane types.
// Included inside the namespace that instantiates them (sh.cpp; kernels.inc once per ISA build).
// NOLINT(build/header_guard): meant for multiple inclusion.

namespace sh_detail {
constexpr double kC0 = 0.28209479177387814;
constexpr double kC1 = 0.4886025119029199;
constexpr double kC2[5] = {1.0925484305920792, -1.0925484305920792, 0.31539156525252005, -1.0925484305920792,
                           0.5462742152960396};
constexpr double kC3[7] = {-0.5900435899266435, 2.890611442640554, -0.4570457994644658, 0.3731763325901154,
                           -0.4570457994644658, 1.445305721320277, -0.5900435899266435};

// Basis values and, when `grad` is non-null, their gradients grad[k*3 + axis].
template <typename T>
inline void BasisAndGrad(int degree, const T d[3], T* basis, T* grad) {
    const T x = d[0], y = d[1], z = d[2];
    auto set = [&](int k, T value, T gx, T gy, T gz) {
        basis[k] = value;
        if (grad) {
            grad[k * 3 + 0] = gx;
            grad[k * 3 + 1] = gy;
            grad[k * 3 + 2] = gz;
        }
    };
    set(0, T(kC0), T(0), T(0), T(0));
    if (degree < 1) return;
    const T c1 = T(kC1);
    set(1, -c1 * y, T(0), -c1, T(0));
    set(2, c1 * z, T(0), T(0), c1);
    set(3, -c1 * x, -c1, T(0), T(0));
    if (degree < 2) return;
    const T xx = x * x, yy = y * y, zz = z * z;
    set(4, T(kC2[0]) * x * y, T(kC2[0]) * y, T(kC2[0]) * x, T(0));
    set(5, T(kC2[1]) * y * z, T(0), T(kC2[1]) * z, T(kC2[1]) * y);
    set(6, T(kC2[2]) * (2 * zz - xx - yy), T(kC2[2]) * (-2 * x), T(kC2[2]) * (-2 * y), T(kC2[2]) * (4 * z));
    set(7, T(kC2[3]) * x * z, T(kC2[3]) * z, T(0), T(kC2[3]) * x);
    set(8, T(kC2[4]) * (xx - yy), T(kC2[4]) * (2 * x), T(kC2[4]) * (-2 * y), T(0));
    if (degree < 3) return;
    // y(3x² − y²), xyz, y(4z² − x² − y²), z(2z² − 3x² − 3y²), x(4z² − x² − y²), z(x² − y²), x(x² − 3y²).
    set(9, T(kC3[0]) * y * (3 * xx - yy), T(kC3[0]) * 6 * x * y, T(kC3[0]) * (3 * xx - 3 * yy), T(0));
    set(10, T(kC3[1]) * x * y * z, T(kC3[1]) * y * z, T(kC3[1]) * x * z, T(kC3[1]) * x * y);
    set(11, T(kC3[2]) * y * (4 * zz - xx - yy), T(kC3[2]) * (-2 * x * y), T(kC3[2]) * (4 * zz - xx - 3 * yy),
        T(kC3[2]) * 8 * y * z);
    set(12, T(kC3[3]) * z * (2 * zz - 3 * xx - 3 * yy), T(kC3[3]) * (-6 * x * z), T(kC3[3]) * (-6 * y * z),
        T(kC3[3]) * (6 * zz - 3 * xx - 3 * yy));
    set(13, T(kC3[4]) * x * (4 * zz - xx - yy), T(kC3[4]) * (4 * zz - 3 * xx - yy), T(kC3[4]) * (-2 * x * y),
        T(kC3[4]) * 8 * x * z);
    set(14, T(kC3[5]) * z * (xx - yy), T(kC3[5]) * 2 * x * z, T(kC3[5]) * (-2 * y * z),
        T(kC3[5]) * (xx - yy));
    set(15, T(kC3[6]) * x * (xx - 3 * yy), T(kC3[6]) * (3 * xx - 3 * yy), T(kC3[6]) * (-6 * x * y), T(0));
}

}  // namespace sh_detail

// out[c] = Σ_k Y_k(d) coeffs[k*3 + c].
template <typename T>
inline void ShEval(int degree, const T* coeffs, const T dir[3], T out[3]) {
    T basis[16];
    sh_detail::BasisAndGrad<T>(degree, dir, basis, nullptr);
    const int k_count = (degree + 1) * (degree + 1);
    for (int c = 0; c < 3; ++c) {
        T sum = 0;
        for (int k = 0; k < k_count; ++k) sum += basis[k] * coeffs[k * 3 + c];
        out[c] = sum;
    }
}

// g_coeffs[k*3 + c] += Y_k g_out[c] (may be null); g_dir += Σ coeffs·g_out ∂Y/∂d.
template <typename T>
inline void ShEvalVjp(int degree, const T* coeffs, const T dir[3], const T g_out[3], T* g_coeffs,
                      T g_dir[3]) {
    T basis[16], grad[48];
    sh_detail::BasisAndGrad<T>(degree, dir, basis, grad);
    const int k_count = (degree + 1) * (degree + 1);
    for (int k = 0; k < k_count; ++k) {
        if (g_coeffs) {
            for (int c = 0; c < 3; ++c) g_coeffs[k * 3 + c] += basis[k] * g_out[c];
        }
        const T weight =
            coeffs[k * 3 + 0] * g_out[0] + coeffs[k * 3 + 1] * g_out[1] + coeffs[k * 3 + 2] * g_out[2];
        for (int a = 0; a < 3; ++a) g_dir[a] += weight * grad[k * 3 + a];
    }
}
