#include "body/pose_io.h"

#include <algorithm>

#include "io/error.h"

namespace gh::body {
namespace {

// Rows of a (N,D) or (D,) array, each of width D; `n` is the pose count (0 while still unknown).
std::vector<std::vector<double>> Rows(const io::Npz& npz, const std::string& key,
                                      const std::vector<int64_t>& widths, const std::string& what) {
    const io::Array& a = npz.Get(key);
    bool ok = false;
    int64_t width = 0, count = 0;
    if (a.shape.size() == 1 || a.shape.size() == 2) {
        width = a.shape.back();
        count = a.shape.size() == 2 ? a.shape[0] : 1;
        ok = widths.empty() ? width > 0 : std::find(widths.begin(), widths.end(), width) != widths.end();
    }
    if (!ok) {
        throw InputError(npz.source(), "key '" + key + "'",
                         "has shape " + io::ShapeString(a.shape) + ", expected " + what);
    }
    std::vector<double> flat = npz.GetDoubles(key);
    std::vector<std::vector<double>> rows(count);
    for (int64_t i = 0; i < count; ++i)
        rows[i].assign(flat.begin() + i * width, flat.begin() + (i + 1) * width);
    return rows;
}

}  // namespace

std::vector<BodyPose> PosesFromNpz(const io::Npz& npz) {
    auto poses = Rows(npz, "poses", {72, 156}, "(N,72) or (N,156)");
    const int64_t n = static_cast<int64_t>(poses.size());
    if (n == 0) throw InputError(npz.source(), "key 'poses'", "holds no poses");

    std::vector<std::vector<double>> betas, trans;
    if (npz.Has("betas")) betas = Rows(npz, "betas", {}, "(N,B) or (B,)");
    if (npz.Has("trans")) trans = Rows(npz, "trans", {3}, "(N,3) or (3,)");
    // A single betas / trans row applies to every pose (AMASS stores one shape per sequence).
    auto check_count = [&](const std::vector<std::vector<double>>& rows, const char* key) {
        if (!rows.empty() && rows.size() != 1 && static_cast<int64_t>(rows.size()) != n) {
            throw InputError(
                npz.source(), std::string("key '") + key + "'",
                "has " + std::to_string(rows.size()) + " rows for " + std::to_string(n) + " poses");
        }
    };
    check_count(betas, "betas");
    check_count(trans, "trans");

    std::vector<BodyPose> out(n);
    for (int64_t i = 0; i < n; ++i) {
        BodyPose& p = out[i];
        // SMPL-H (156): 22 body joints, then hands; SMPL's hand joints 22–23 stay at rest.
        const int64_t body = poses[i].size() == 72 ? 72 : 66;
        std::copy(poses[i].begin(), poses[i].begin() + body, p.axis_angle.begin());
        if (!betas.empty()) p.betas = betas[betas.size() == 1 ? 0 : i];
        if (!trans.empty()) {
            const auto& t = trans[trans.size() == 1 ? 0 : i];
            p.trans = Eigen::Vector3d(t[0], t[1], t[2]);
        }
    }
    return out;
}

}  // namespace gh::body
