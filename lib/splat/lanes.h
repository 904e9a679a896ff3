// Scalar "lanes" for the lane-generic preprocessing code (project_lanes.inc): the same helper names that the
// vector lane types of lanes_vec.inc provide, so one source serves double (finite-difference tests), float
// without SIMD, and 4/8-wide float vectors. Masks are bool here.
#pragma once

#include <algorithm>
#include <cmath>

namespace gh::splat::internal {

inline bool And(bool a, bool b) { return a && b; }
inline bool Or(bool a, bool b) { return a || b; }
inline bool Not(bool a) { return !a; }
template <typename T>
inline T Select(bool m, T a, T b) {
    return m ? a : b;
}
template <typename T>
inline bool IsFinite(T x) {
    return std::isfinite(x);
}
template <typename T>
inline T Sqrt(T x) {
    return std::sqrt(x);
}
template <typename T>
inline T Abs(T x) {
    return std::abs(x);
}
template <typename T>
inline T Min(T a, T b) {
    return std::min(a, b);
}
template <typename T>
inline T Max(T a, T b) {
    return std::max(a, b);
}
template <typename T>
inline T Exp(T x) {
    return std::exp(x);
}
template <typename T>
inline T Log(T x) {
    return std::log(x);
}
template <typename T>
inline T Ceil(T x) {
    return std::ceil(x);
}
template <typename T>
inline T Floor(T x) {
    return std::floor(x);
}
// Lane access: a scalar is its own single lane.
template <typename T>
inline T LaneOf(T x, int) {
    return x;
}
template <typename T, typename V>
inline void SetLane(T* x, int, V value) {
    *x = static_cast<T>(value);
}

// A lane vector to kLaneCount consecutive values.
template <typename T, typename V>
inline void StoreLanes(T x, V* values) {
    values[0] = static_cast<V>(x);
}

}  // namespace gh::splat::internal
