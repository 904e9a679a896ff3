#include "body/pose_io.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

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

std::string SourcePoseComment(const BodyPose& pose) {
    std::string line = "source_pose axis_angle";
    char buf[32];
    const auto add = [&](double v) {
        std::snprintf(buf, sizeof(buf), " %.17g", v);
        line += buf;
    };
    for (double v : pose.axis_angle) add(v);
    line += " betas";
    for (double v : pose.betas) add(v);
    line += " trans";
    for (int k = 0; k < 3; ++k) add(pose.trans[k]);
    return line;
}

std::optional<BodyPose> ParseSourcePoseComment(const std::vector<std::string>& comments,
                                               const std::string& source) {
    const std::string key = "source_pose ";
    const auto it = std::find_if(comments.begin(), comments.end(),
                                 [&](const std::string& c) { return c.rfind(key, 0) == 0; });
    if (it == comments.end()) return std::nullopt;
    const auto bad = [&](const std::string& why) { return InputError(source, "comment 'source_pose'", why); };
    std::istringstream in(it->substr(key.size()));
    std::string word;
    std::vector<double>* section = nullptr;
    std::vector<double> axis_angle, betas, trans;
    std::vector<std::string> seen;
    while (in >> word) {
        if (word == "axis_angle" || word == "betas" || word == "trans") {
            if (std::find(seen.begin(), seen.end(), word) != seen.end()) throw bad("repeats '" + word + "'");
            seen.push_back(word);
            section = word == "axis_angle" ? &axis_angle : word == "betas" ? &betas : &trans;
            continue;
        }
        if (!section) throw bad("does not start with 'axis_angle'");
        char* end = nullptr;
        const double v = std::strtod(word.c_str(), &end);
        if (end == word.c_str() || *end != '\0' || !std::isfinite(v))
            throw bad("holds '" + word + "', not a finite number");
        section->push_back(v);
    }
    if (seen.size() != 3) throw bad("needs the sections axis_angle, betas and trans");
    if (axis_angle.size() != kSmplPoseDim)
        throw bad("has " + std::to_string(axis_angle.size()) + " axis-angle values, expected " +
                  std::to_string(kSmplPoseDim));
    if (trans.size() != 3) throw bad("has " + std::to_string(trans.size()) + " trans values, expected 3");
    BodyPose pose;
    std::copy(axis_angle.begin(), axis_angle.end(), pose.axis_angle.begin());
    pose.betas = betas;
    pose.trans = Eigen::Vector3d(trans[0], trans[1], trans[2]);
    return pose;
}

}  // namespace gh::body
