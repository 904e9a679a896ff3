#include "parse/part_motion.h"

#include <cmath>

#include "io/data_path.h"
#include "io/error.h"
#include "text/minilm.h"
#include "text/safetensors.h"

namespace gh::parse {
namespace {

float Gelu(float x) { return 0.5f * x * (1.0f + std::erf(x * 0.70710678118654752f)); }

// Block `index` of rows × cols floats of a row-major tensor, as a matrix.
Eigen::MatrixXf Slab(const std::vector<float>& all, int64_t index, int64_t rows, int64_t cols) {
    return Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        all.data() + index * rows * cols, static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(cols));
}

}  // namespace

std::string ResolvePartMotionPath(const std::string& explicit_path) {
    return io::ResolveDataPath(explicit_path,
                               {"part-motion head", "GH_PART_MOTION", "parse/part_motion.safetensors", "",
                                "pass --motion-head FILE or set GH_PART_MOTION"});
}

PartMotionHead PartMotionHead::Load(const std::string& path) {
    const text::SafeTensors st = text::SafeTensors::Read(path);
    constexpr int64_t D = text::MiniLmEncoder::kDim;
    const auto w1_info = st.Info("w1");
    if (w1_info.shape.size() != 3 || w1_info.shape[0] < 1 || w1_info.shape[0] > 64 || w1_info.shape[1] < 1 ||
        w1_info.shape[1] > 4096 || w1_info.shape[2] != D)
        throw InputError(path, "tensor 'w1'", "expected shape (E, H, 384) with 1 <= E <= 64, 1 <= H <= 4096");
    const int64_t E = w1_info.shape[0], H = w1_info.shape[1];
    const auto w2_info = st.Info("w2");
    if (w2_info.shape.size() != 4 || w2_info.shape[0] != E || w2_info.shape[1] != kNumParts ||
        w2_info.shape[2] < 1 || w2_info.shape[2] > 4096 || w2_info.shape[3] != 2 * H + kNumParts)
        throw InputError(path, "tensor 'w2'", "expected shape (E, 6, G, 2H + 6)");
    const int64_t G = w2_info.shape[2], F = 2 * H + kNumParts;
    auto floats = [&](const char* name, const std::vector<int64_t>& shape) {
        std::vector<float> v = st.Floats(name, shape);
        for (float x : v)
            if (!std::isfinite(x))
                throw InputError(path, std::string("tensor '") + name + "'", "is not finite");
        return v;
    };
    const auto w1 = floats("w1", {E, H, D}), b1 = floats("b1", {E, H}),
               att = floats("att", {E, kNumParts, H});
    const auto w2 = floats("w2", {E, kNumParts, G, F}), b2 = floats("b2", {E, kNumParts, G});
    const auto v = floats("v", {E, kNumParts, G}), c = floats("c", {E, kNumParts});
    PartMotionHead h;
    h.source_ = path;
    for (int64_t e = 0; e < E; ++e) {
        Member m;
        m.w1 = Slab(w1, e, H, D);
        m.b1 = Slab(b1, e, H, 1);
        m.att = Slab(att, e, kNumParts, H);
        for (int p = 0; p < kNumParts; ++p) m.w2[p] = Slab(w2, e * kNumParts + p, G, F);
        m.b2 = Slab(b2, e, kNumParts, G);
        m.v = Slab(v, e, kNumParts, G);
        m.c = Slab(c, e, kNumParts, 1);
        h.members_.push_back(std::move(m));
    }
    return h;
}

std::array<float, kNumParts> PartMotionHead::Logits(const Tokens& tokens,
                                                    const std::array<float, kNumParts>& parser) const {
    if (tokens.cols() != text::MiniLmEncoder::kDim || tokens.rows() < 1)
        throw Error("part-motion head: token states must be T x " +
                    std::to_string(text::MiniLmEncoder::kDim) + " with T >= 1");
    std::array<float, kNumParts> out{};
    for (const Member& m : members_) {
        const Eigen::Index H = m.w1.rows();
        Eigen::MatrixXf u = (tokens * m.w1.transpose()).rowwise() + m.b1.transpose();  // T × H
        u = u.unaryExpr(&Gelu);
        const Eigen::MatrixXf scores = u * m.att.transpose();  // T × 6
        // f = [pooled (per part); mean; parser bits]: only the pooled block changes from part to part.
        Eigen::VectorXf f(2 * H + kNumParts);
        f.segment(H, H) = u.colwise().mean().transpose();
        for (int q = 0; q < kNumParts; ++q) f[2 * H + q] = parser[q];
        for (int p = 0; p < kNumParts; ++p) {
            Eigen::VectorXf a = scores.col(p);
            a = (a.array() - a.maxCoeff()).exp();
            a /= a.sum();
            f.head(H) = u.transpose() * a;
            const Eigen::VectorXf g = ((m.w2[p] * f) + m.b2.row(p).transpose()).unaryExpr(&Gelu);
            out[p] += m.v.row(p).dot(g) + m.c[p];
        }
    }
    for (float& x : out) x /= static_cast<float>(members_.size());
    return out;
}

}  // namespace gh::parse
