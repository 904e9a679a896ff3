#include "eval/features.h"

#include <tbb/parallel_for.h>

#include <cmath>
#include <cstring>

#include "body/pose_io.h"
#include "io/error.h"

namespace gh::eval {

const std::array<std::vector<int>, body::kNumParts> kPartJoints = {{
    {12, 15},              // head: neck, head
    {13, 16, 18, 20, 22},  // left_arm: collar, shoulder, elbow, wrist, hand
    {14, 17, 19, 21, 23},  // right_arm
    {0, 3, 6, 9},          // torso: pelvis, spine1–3
    {1, 4, 7, 10},         // left_leg: hip, knee, ankle, foot
    {2, 5, 8, 11},         // right_leg
}};

RowMatrixXd PoseFeatures(const std::vector<body::BodyPose>& poses, const body::BodyModel& model) {
    const int64_t n = static_cast<int64_t>(poses.size());
    RowMatrixXd x(n, 3 * body::kNumSmplJoints);
    tbb::parallel_for(int64_t{0}, n, [&](int64_t i) {
        body::BodyPose p;
        p.axis_angle = poses[static_cast<size_t>(i)].axis_angle;  // zero betas, zero trans (see the header)
        const body::RowMatrixX3d j = body::PoseBody(model, p).smpl_joints();
        for (int k = 0; k < body::kNumSmplJoints; ++k) {
            for (int c = 0; c < 3; ++c) x(i, 3 * k + c) = j(k, c) - j(0, c);
        }
    });
    return x;
}

RowMatrixXd RootRelativeJoints(const std::vector<double>& joints, int64_t n) {
    RowMatrixXd x(n, 3 * body::kNumSmplJoints);
    for (int64_t i = 0; i < n; ++i) {
        const double* row = joints.data() + i * 3 * body::kNumSmplJoints;
        for (int k = 0; k < 3 * body::kNumSmplJoints; ++k) x(i, k) = row[k] - row[k % 3];
    }
    return x;
}

RowMatrixXd SelectJoints(const RowMatrixXd& x, const std::vector<int>& joints) {
    RowMatrixXd out(x.rows(), 3 * static_cast<int64_t>(joints.size()));
    for (size_t k = 0; k < joints.size(); ++k) out.middleCols(3 * k, 3) = x.middleCols(3 * joints[k], 3);
    return out;
}

namespace {

// The array as an N×D float64 matrix in one conversion (large feature sets: no intermediate copies), with the
// same finiteness check and message as Npz::GetDoubles. Converted in parallel row blocks (a plain loop the
// compiler vectorises); the first non-finite value in flat order is reported, whatever the thread count.
RowMatrixXd FiniteMatrix(const io::Npz& npz, const std::string& key, int64_t n, int64_t d) {
    const io::Array& a = npz.Get(key);
    if (!a.is_numeric())
        throw InputError(npz.source(), "key '" + key + "'", "is str, expected a numeric array");
    if (a.dtype != io::DType::kF4 && a.dtype != io::DType::kF8) {
        const std::vector<double> v = npz.GetDoubles(key);
        return Eigen::Map<const RowMatrixXd>(v.data(), n, d);
    }
    RowMatrixXd x(n, d);
    const int64_t total = n * d, chunk = int64_t{1} << 18;
    const int64_t chunks = (total + chunk - 1) / chunk;
    std::vector<int64_t> bad(static_cast<size_t>(chunks), -1);
    const bool f4 = a.dtype == io::DType::kF4;
    tbb::parallel_for(int64_t{0}, chunks, [&](int64_t c) {
        const int64_t i0 = c * chunk, i1 = std::min(total, i0 + chunk);
        double* out = x.data();
        // Non-finite ⇔ all exponent bits set; an OR of integer tests vectorises, std::isfinite does not.
        uint32_t nonfinite = 0;
        if (f4) {
            const float* in = reinterpret_cast<const float*>(a.data.data());
            const uint32_t* bits = reinterpret_cast<const uint32_t*>(a.data.data());
            for (int64_t i = i0; i < i1; ++i) {
                out[i] = in[i];
                nonfinite |= (bits[i] & 0x7f800000u) == 0x7f800000u;
            }
        } else {
            std::memcpy(out + i0, a.data.data() + 8 * i0, static_cast<size_t>(i1 - i0) * 8);
            const uint64_t* bits = reinterpret_cast<const uint64_t*>(a.data.data());
            for (int64_t i = i0; i < i1; ++i) {
                nonfinite |= (bits[i] & 0x7ff0000000000000ull) == 0x7ff0000000000000ull;
            }
        }
        if (nonfinite) {
            for (int64_t i = i0; i < i1 && bad[static_cast<size_t>(c)] < 0; ++i) {
                if (!std::isfinite(out[i])) bad[static_cast<size_t>(c)] = i;
            }
        }
    });
    for (const int64_t i : bad) {
        if (i >= 0) {
            throw InputError(npz.source(), "key '" + key + "'",
                             "has a non-finite value " + std::to_string(x.data()[i]) + " at flat index " +
                                 std::to_string(i));
        }
    }
    return x;
}

}  // namespace

FeatureSet LoadFeatureSet(const io::Npz& npz, const std::string& key, const std::string& body_path) {
    FeatureSet f;
    f.source = npz.source();
    f.key = !key.empty() ? key : (npz.Has("features") || !npz.Has("poses") ? "features" : "poses");
    const std::string field = "key '" + f.key + "'";
    const io::Array& a = npz.Get(f.key);  // throws "is missing" naming the file and key
    if (f.key == "poses") {
        f.kind = "poses";
        const std::vector<body::BodyPose> poses = body::PosesFromNpz(npz);
        const body::BodyModel model = body::LoadBodyModel(body::ResolveBodyModelPath(body_path));
        f.x = PoseFeatures(poses, model);
    } else if (f.key == "joints") {
        if (a.shape.size() != 3 || a.shape[1] != body::kNumSmplJoints || a.shape[2] != 3) {
            throw InputError(f.source, field,
                             "has shape " + io::ShapeString(a.shape) + ", expected (N,24,3)");
        }
        f.kind = "joints";
        f.x = RootRelativeJoints(npz.GetDoubles(f.key), a.shape[0]);
    } else {
        f.kind = "features";
        if (a.shape.size() != 2 && a.shape.size() != 3) {
            throw InputError(f.source, field,
                             "has shape " + io::ShapeString(a.shape) + ", expected (N,D) or (T,S,D)");
        }
        const int64_t d = a.shape.back();
        const int64_t n = a.size() / std::max<int64_t>(d, 1);
        if (d == 0 || n == 0) throw InputError(f.source, field, "is empty");
        f.x = FiniteMatrix(npz, f.key, n, d);
        if (a.shape.size() == 3) {
            f.group.resize(static_cast<size_t>(n));
            for (int64_t i = 0; i < n; ++i) f.group[static_cast<size_t>(i)] = i / a.shape[1];
        }
    }
    if (f.group.empty() && npz.Has("text_ids")) {
        const io::Array& t = npz.Get("text_ids");
        if (t.shape.size() != 1 || t.shape[0] != f.x.rows()) {
            throw InputError(f.source, "key 'text_ids'",
                             "has shape " + io::ShapeString(t.shape) + ", expected (" +
                                 std::to_string(f.x.rows()) + ",) to match " + field);
        }
        f.group = npz.GetInts("text_ids");
    }
    return f;
}

}  // namespace gh::eval
