// Vector lane types for the lane-generic preprocessing (project_lanes.inc): F = GH_LANES floats, D = the same
// bytes of doubles (GH_LANES/2), M/MD = their masks, with the helper names of lanes.h. Included inside an ISA
// namespace by kernels.inc, whose translation unit is compiled for that ISA (baseline, AVX2 or AVX-512
// flags); the tile kernels use it too, for lanes::ExpClamped. Vector extensions only, except sqrt (below).
// NOLINT(build/header_guard): meant for multiple inclusion.

namespace lanes {
typedef float VF __attribute__((vector_size(GH_LANES * 4)));
typedef int32_t VI __attribute__((vector_size(GH_LANES * 4)));
typedef double VD __attribute__((vector_size(GH_LANES * 4)));
typedef int64_t VL __attribute__((vector_size(GH_LANES * 4)));
typedef float VFH __attribute__((vector_size(GH_LANES * 2)));  // half a float vector

// e^x for x already clamped to [−87.34, 88.38]: Cody–Waite reduction by ln 2 and the Cephes expf polynomial
// (≈ 1 ulp). Shared by Exp below and the tile kernels' ExpNonPositive8, which clamp differently.
inline VF ExpClamped(VF x) {
    const float magic = 12582912.f;  // 1.5·2²³: adding and subtracting rounds to the nearest integer
    const VF n = (x * 1.44269504088896341f + magic) - magic;
    VF r = x - n * 0.693359375f;
    r = r - n * -2.12194440e-4f;
    VF p = VF{} + 1.9875691500e-4f;
    p = p * r + 1.3981999507e-3f;
    p = p * r + 8.3334519073e-3f;
    p = p * r + 4.1665795894e-2f;
    p = p * r + 1.6666665459e-1f;
    p = p * r + 5.0000001201e-1f;
    p = p * r * r + r + 1.f;
    const VI bits = (__builtin_convertvector(n, VI) + 127) << 23;
    return p * (VF)bits;  // a bit cast between same-size vector types
}
}  // namespace lanes

constexpr int kLaneCount = GH_LANES;

struct M {
    lanes::VI v;
};
struct MD {
    lanes::VL v;
};

struct F {
    lanes::VF v;
    F() = default;
    F(double x) : v(lanes::VF{} + static_cast<float>(x)) {}  // NOLINT: broadcast, as a scalar literal reads
    explicit F(lanes::VF x) : v(x) {}
    float operator[](int l) const { return v[l]; }
    F& operator+=(F o) {
        v += o.v;
        return *this;
    }
    F& operator-=(F o) {
        v -= o.v;
        return *this;
    }
    F& operator*=(F o) {
        v *= o.v;
        return *this;
    }
    F& operator/=(F o) {
        v /= o.v;
        return *this;
    }
};
struct D {
    lanes::VD v;
    D() = default;
    D(double x) : v(lanes::VD{} + x) {}  // NOLINT: broadcast
    explicit D(lanes::VD x) : v(x) {}
    double operator[](int l) const { return v[l]; }
};

inline F operator+(F a, F b) { return F(a.v + b.v); }
inline F operator-(F a, F b) { return F(a.v - b.v); }
inline F operator*(F a, F b) { return F(a.v * b.v); }
inline F operator/(F a, F b) { return F(a.v / b.v); }
inline F operator-(F a) { return F(-a.v); }
inline M operator<(F a, F b) { return M{a.v < b.v}; }
inline M operator<=(F a, F b) { return M{a.v <= b.v}; }
inline M operator>(F a, F b) { return M{a.v > b.v}; }
inline M operator>=(F a, F b) { return M{a.v >= b.v}; }
inline D operator+(D a, D b) { return D(a.v + b.v); }
inline D operator-(D a, D b) { return D(a.v - b.v); }
inline D operator*(D a, D b) { return D(a.v * b.v); }
inline D operator/(D a, D b) { return D(a.v / b.v); }
inline MD operator>(D a, D b) { return MD{a.v > b.v}; }

inline M And(M a, M b) { return M{a.v & b.v}; }
inline M Or(M a, M b) { return M{a.v | b.v}; }
inline M Not(M a) { return M{~a.v}; }
inline MD And(MD a, MD b) { return MD{a.v & b.v}; }
inline F Select(M m, F a, F b) { return F(m.v ? a.v : b.v); }
inline D Select(MD m, D a, D b) { return D(m.v ? a.v : b.v); }
inline bool LaneOf(M m, int l) { return m.v[l] != 0; }
inline float LaneOf(F x, int l) { return x.v[l]; }
template <typename V>
inline void SetLane(F* x, int l, V value) {
    x->v[l] = static_cast<float>(value);
}
inline void StoreLanes(F x, float* values) { std::memcpy(values, &x.v, sizeof(x.v)); }

// x − x is 0 exactly for finite x and NaN for ±Inf and NaN.
inline M IsFinite(F x) { return M{(x.v - x.v) == 0}; }
inline MD IsFinite(D x) { return MD{(x.v - x.v) == 0}; }
inline F Abs(F x) { return F((lanes::VF)((lanes::VI)x.v & 0x7fffffff)); }
inline D Abs(D x) { return D((lanes::VD)((lanes::VL)x.v & 0x7fffffffffffffffLL)); }
inline F Min(F a, F b) { return F(a.v < b.v ? a.v : b.v); }
inline F Max(F a, F b) { return F(a.v > b.v ? a.v : b.v); }
inline D Min(D a, D b) { return D(a.v < b.v ? a.v : b.v); }

// Square roots: GCC has no element-wise sqrt for generic vectors (clang's __builtin_elementwise_sqrt), and a
// lane loop of std::sqrt keeps its errno branch per lane; so sqrtps/sqrtpd on x86-64, fsqrt (v) on aarch64,
// the lane loop elsewhere. All are the correctly rounded IEEE square root.
inline F Sqrt(F x) {
#if defined(__x86_64__) && GH_LANES == 8
    return F(__builtin_ia32_sqrtps256(x.v));
#elif defined(__x86_64__) && GH_LANES == 4
    return F(__builtin_ia32_sqrtps(x.v));
#elif defined(__aarch64__) && GH_LANES == 4
    return F((lanes::VF)vsqrtq_f32((float32x4_t)x.v));
#else
    F r;
    for (int l = 0; l < kLaneCount; ++l) r.v[l] = std::sqrt(x.v[l]);
    return r;
#endif
}
inline D Sqrt(D x) {
#if defined(__x86_64__) && GH_LANES == 8
    return D(__builtin_ia32_sqrtpd256(x.v));
#elif defined(__x86_64__) && GH_LANES == 4
    return D(__builtin_ia32_sqrtpd(x.v));
#elif defined(__aarch64__) && GH_LANES == 4
    return D((lanes::VD)vsqrtq_f64((float64x2_t)x.v));
#else
    D r;
    for (int l = 0; l < kLaneCount / 2; ++l) r.v[l] = std::sqrt(x.v[l]);
    return r;
#endif
}

// Round toward ±Inf through the integer conversion where |x| < 2²³ (beyond, every float is an integer; Inf
// and NaN pass through).
inline F Floor(F x) {
    const lanes::VF t = __builtin_convertvector(__builtin_convertvector(x.v, lanes::VI), lanes::VF);
    const lanes::VF f = t > x.v ? t - 1.f : t;
    return F((lanes::VI)(Abs(x).v < 8388608.f) ? f : x.v);
}
inline F Ceil(F x) {
    const lanes::VF t = __builtin_convertvector(__builtin_convertvector(x.v, lanes::VI), lanes::VF);
    const lanes::VF c = t < x.v ? t + 1.f : t;
    return F((lanes::VI)(Abs(x).v < 8388608.f) ? c : x.v);
}

// e^x: Cody–Waite reduction by ln 2 and the Cephes expf polynomial (≈ 1 ulp); +Inf above 88.72 and 0 below
// −87.34, as expf overflows and underflows.
inline F Exp(F x) {
    const lanes::VF xc = Min(Max(x, F(-87.3365f)), F(88.3762626647949f)).v;
    lanes::VF e = lanes::ExpClamped(xc);
    e = x.v > 88.7228391f ? lanes::VF{} + std::numeric_limits<float>::infinity() : e;
    e = x.v < -87.3365f ? lanes::VF{} : e;
    return F(x.v != x.v ? x.v : e);  // NaN stays NaN
}

// ln x for positive normal x: exponent split and the Cephes logf polynomial (≈ 1 ulp).
inline F Log(F x) {
    const lanes::VI bits = (lanes::VI)x.v;
    lanes::VF e = __builtin_convertvector(((bits >> 23) & 0xff) - 126, lanes::VF);
    lanes::VF m = (lanes::VF)((bits & 0x807fffff) | 0x3f000000);  // mantissa in [0.5, 1)
    const lanes::VI small = m < 0.707106781186547524f;
    e = small ? e - 1.f : e;
    m = small ? m + m - 1.f : m - 1.f;
    const lanes::VF z = m * m;
    lanes::VF y = lanes::VF{} + 7.0376836292E-2f;
    y = y * m - 1.1514610310E-1f;
    y = y * m + 1.1676998740E-1f;
    y = y * m - 1.2420140846E-1f;
    y = y * m + 1.4249322787E-1f;
    y = y * m - 1.6668057665E-1f;
    y = y * m + 2.0000714765E-1f;
    y = y * m - 2.4999993993E-1f;
    y = y * m + 3.3333331174E-1f;
    y = y * m * z;
    y = y + e * -2.12194440e-4f;
    y = y - 0.5f * z;
    return F(m + y + e * 0.693359375f);
}

// The low and high halves of a float vector as double vectors, and back.
inline D LowD(F x) {
    lanes::VFH h;
    std::memcpy(&h, &x.v, sizeof(h));
    return D(__builtin_convertvector(h, lanes::VD));
}
inline D HighD(F x) {
    lanes::VFH h;
    std::memcpy(&h, reinterpret_cast<const char*>(&x.v) + sizeof(h), sizeof(h));
    return D(__builtin_convertvector(h, lanes::VD));
}
inline F JoinF(D lo, D hi) {
    const lanes::VFH l = __builtin_convertvector(lo.v, lanes::VFH),
                     h = __builtin_convertvector(hi.v, lanes::VFH);
    F r;
    std::memcpy(&r.v, &l, sizeof(l));
    std::memcpy(reinterpret_cast<char*>(&r.v) + sizeof(l), &h, sizeof(h));
    return r;
}
