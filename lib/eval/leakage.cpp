#include "eval/leakage.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "eval/features.h"
#include "io/error.h"

namespace gh::eval {
namespace {

std::vector<std::array<double, body::kSmplPoseDim>> ReadPoses(const io::Npz& npz, const std::string& key) {
    const io::Array& a = npz.Get(key);
    if (a.shape.size() != 2 || (a.shape[1] != 72 && a.shape[1] != 156)) {
        throw InputError(npz.source(), "key '" + key + "'",
                         "has shape " + io::ShapeString(a.shape) + ", expected (M,72) or (M,156)");
    }
    const std::vector<double> v = npz.GetDoubles(key);
    const int64_t w = a.shape[1];
    std::vector<std::array<double, body::kSmplPoseDim>> out(static_cast<size_t>(a.shape[0]));
    for (size_t m = 0; m < out.size(); ++m) {
        out[m].fill(0.0);
        // SMPL-H: the 22 body joints; SMPL's hand joints 22–23 stay at rest (as pose_io does).
        std::copy_n(v.begin() + static_cast<int64_t>(m) * w, w == 72 ? 72 : 66, out[m].begin());
    }
    return out;
}

}  // namespace

double RotationAngleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    const Eigen::Matrix3d r = body::AxisAngleToMatrix(a).transpose() * body::AxisAngleToMatrix(b);
    return Eigen::AngleAxisd(r).angle();
}

LeakageResult SemanticLeakage(const std::vector<std::array<double, body::kSmplPoseDim>>& base,
                              const std::vector<std::array<double, body::kSmplPoseDim>>& edit,
                              const std::vector<int64_t>& edited) {
    if (base.size() != edit.size() || base.size() != edited.size() || base.empty()) {
        throw Error("leakage: poses_base, poses_edit and edited_part must have the same, non-zero length");
    }
    LeakageResult r;
    std::array<std::array<double, body::kNumParts>, body::kNumParts> sum{};
    for (size_t m = 0; m < base.size(); ++m) {
        const int64_t e = edited[m];
        if (e < 0 || e >= body::kNumParts) {
            throw Error("leakage: edited_part " + std::to_string(e) + " at index " + std::to_string(m) +
                        " is not a part index 0..5");
        }
        ++r.pairs[static_cast<size_t>(e)];
        for (int p = 0; p < body::kNumParts; ++p) {
            double part = 0;
            for (int j : kPartJoints[static_cast<size_t>(p)]) {
                const Eigen::Vector3d a(base[m][3 * j], base[m][3 * j + 1], base[m][3 * j + 2]);
                const Eigen::Vector3d b(edit[m][3 * j], edit[m][3 * j + 1], edit[m][3 * j + 2]);
                part += RotationAngleBetween(a, b);
            }
            sum[static_cast<size_t>(e)][static_cast<size_t>(p)] +=
                part / static_cast<double>(kPartJoints[static_cast<size_t>(p)].size()) * 180.0 / M_PI;
        }
    }
    double diag = 0, off = 0;
    int64_t rows = 0;
    for (int e = 0; e < body::kNumParts; ++e) {
        for (int p = 0; p < body::kNumParts; ++p) {
            r.matrix[e][p] = r.pairs[e] > 0 ? sum[e][p] / static_cast<double>(r.pairs[e])
                                            : std::numeric_limits<double>::quiet_NaN();
        }
        if (r.pairs[e] == 0) continue;
        ++rows;
        diag += r.matrix[e][e];
        for (int p = 0; p < body::kNumParts; ++p) off += p == e ? 0.0 : r.matrix[e][p];
    }
    r.diagonal_mean = diag / static_cast<double>(rows);
    r.off_diagonal_mean = off / static_cast<double>(rows * (body::kNumParts - 1));
    return r;
}

LeakageResult SemanticLeakageFromNpz(const io::Npz& npz) {
    const auto base = ReadPoses(npz, "poses_base");
    const auto edit = ReadPoses(npz, "poses_edit");
    const io::Array& a = npz.Get("edited_part");
    if (a.shape.size() != 1 || a.shape[0] != static_cast<int64_t>(base.size()) ||
        edit.size() != base.size()) {
        throw InputError(npz.source(), "key 'edited_part'",
                         "has shape " + io::ShapeString(a.shape) + ", expected (M,) with M = " +
                             std::to_string(base.size()) + " rows of poses_base and poses_edit");
    }
    std::vector<int64_t> edited;
    if (a.is_numeric()) {
        edited = npz.GetInts("edited_part");
    } else {
        for (const std::string& s : a.Strings()) {
            auto it = std::find(body::kPartNames.begin(), body::kPartNames.end(), s);
            if (it == body::kPartNames.end()) {
                throw InputError(npz.source(), "key 'edited_part'", "has unknown part '" + s + "'");
            }
            edited.push_back(it - body::kPartNames.begin());
        }
    }
    for (size_t m = 0; m < edited.size(); ++m) {
        if (edited[m] < 0 || edited[m] >= body::kNumParts) {
            throw InputError(npz.source(), "key 'edited_part'",
                             "has " + std::to_string(edited[m]) + " at index " + std::to_string(m) +
                                 ", expected a part index 0..5");
        }
    }
    return SemanticLeakage(base, edit, edited);
}

PenetrationResult PenetrationStats(const io::Npz& npz) {
    const io::Array& a = npz.Get("penetration");
    if ((a.shape.size() != 1 && a.shape.size() != 2) || a.size() == 0) {
        throw InputError(npz.source(), "key 'penetration'",
                         "has shape " + io::ShapeString(a.shape) + ", expected non-empty (T,) or (T,K)");
    }
    const std::vector<double> v = npz.GetDoubles("penetration");
    PenetrationResult r;
    r.frames = a.shape[0];
    const int64_t k = a.shape.size() == 2 ? a.shape[1] : 1;
    r.max = -std::numeric_limits<double>::infinity();
    int64_t hit = 0;
    for (int64_t t = 0; t < r.frames; ++t) {
        bool any = false;
        for (int64_t j = 0; j < k; ++j) {
            const double x = v[static_cast<size_t>(t * k + j)];
            r.mean += x;
            r.max = std::max(r.max, x);
            any = any || x > 0;
        }
        hit += any ? 1 : 0;
    }
    r.mean /= static_cast<double>(v.size());
    r.fraction_frames = static_cast<double>(hit) / static_cast<double>(r.frames);
    return r;
}

}  // namespace gh::eval
