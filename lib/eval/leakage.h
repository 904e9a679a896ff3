// Semantic leakage (ours; seed 000's central claim is that editing one part's text leaves the other parts
// alone): for pairs of generations that differ only in one part's text, how far each part's joints rotate.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "body/body_model.h"
#include "io/npz.h"

namespace gh::eval {

struct LeakageResult {
    // matrix[e][p]: mean over pairs whose edited part is e of part p's change — the mean over p's joints of
    // the rotation angle (degrees) between the two poses' local joint rotations. NaN where no pair edits e.
    std::array<std::array<double, body::kNumParts>, body::kNumParts> matrix;
    std::array<int64_t, body::kNumParts> pairs{};  // pairs per edited part
    double diagonal_mean = 0;                      // the intended change, over rows with pairs
    double off_diagonal_mean = 0;                  // the leakage
};

// Angle (radians, [0, π]) of R(a)ᵀ R(b) for two axis-angle vectors.
double RotationAngleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b);

// Pairs m: base[m], edit[m] (24×3 axis-angle each, joint-major) and the part index edited[m] ∈ [0, 6).
LeakageResult SemanticLeakage(const std::vector<std::array<double, body::kSmplPoseDim>>& base,
                              const std::vector<std::array<double, body::kSmplPoseDim>>& edit,
                              const std::vector<int64_t>& edited);

// Reads `poses_base` (M,72|156), `poses_edit` (M,72|156) and `edited_part` (M,) integer P index (or part
// names, U (M,)) from one NPZ; errors name the file and the key.
LeakageResult SemanticLeakageFromNpz(const io::Npz& npz);

// Provisional (animate does not exist yet): per-frame penetration depth in metres, `penetration` (T,) or
// (T,K) for K objects / body parts. mean over all values, max, and the fraction of frames where any value >
// 0.
struct PenetrationResult {
    double mean = 0, max = 0, fraction_frames = 0;
    int64_t frames = 0;
};
PenetrationResult PenetrationStats(const io::Npz& npz);

}  // namespace gh::eval
