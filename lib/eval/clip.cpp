#include "eval/clip.h"

#include <algorithm>
#include <map>
#include <numeric>
#include <random>

#include "io/error.h"
#include "io/npz.h"

namespace gh::eval {
namespace {

RowMatrixXd ReadMatrix(const io::Npz& npz, const std::string& key) {
    const io::Array& a = npz.Get(key);
    if ((a.shape.size() != 1 && a.shape.size() != 2) || a.size() == 0) {
        throw InputError(npz.source(), "key '" + key + "'",
                         "has shape " + io::ShapeString(a.shape) + ", expected (D,) or (V,D)");
    }
    const std::vector<double> v = npz.GetDoubles(key);
    const int64_t d = a.shape.back();
    return Eigen::Map<const RowMatrixXd>(v.data(), static_cast<int64_t>(v.size()) / d, d);
}

double Cosine(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    const double n = a.norm() * b.norm();
    if (n == 0) throw Error("CLIP: cosine of a zero-length embedding");
    return a.dot(b) / n;
}

class NpzEmbeddingSource : public EmbeddingSource {
  public:
    explicit NpzEmbeddingSource(std::string text_npz) : text_npz_(std::move(text_npz)) {}

    RowMatrixXd ImageEmbeddings(const std::string& render_set) override {
        return ReadMatrix(io::ReadNpz(render_set), "image_embeds");
    }

    RowMatrixXd TextEmbeddings(const std::vector<std::string>& prompts) override {
        const io::Npz npz = io::ReadNpz(text_npz_);
        const RowMatrixXd all = ReadMatrix(npz, "text_embeds");
        if (prompts.empty()) return all;
        if (!npz.Has("prompts")) {
            if (static_cast<int64_t>(prompts.size()) != all.rows()) {
                throw InputError(text_npz_, "key 'text_embeds'",
                                 "has " + std::to_string(all.rows()) + " rows for " +
                                     std::to_string(prompts.size()) + " prompts (and no 'prompts' key)");
            }
            return all;
        }
        const std::vector<std::string> names = npz.Get("prompts").Strings();
        if (static_cast<int64_t>(names.size()) != all.rows()) {
            throw InputError(text_npz_, "key 'prompts'", "does not match the rows of 'text_embeds'");
        }
        RowMatrixXd out(static_cast<int64_t>(prompts.size()), all.cols());
        for (size_t i = 0; i < prompts.size(); ++i) {
            auto it = std::find(names.begin(), names.end(), prompts[i]);
            if (it == names.end())
                throw InputError(text_npz_, "key 'prompts'", "has no '" + prompts[i] + "'");
            out.row(static_cast<int64_t>(i)) = all.row(it - names.begin());
        }
        return out;
    }

  private:
    std::string text_npz_;
};

}  // namespace

std::unique_ptr<EmbeddingSource> MakeNpzEmbeddingSource(std::string text_npz) {
    return std::make_unique<NpzEmbeddingSource>(std::move(text_npz));
}

ClipScoreResult ClipScore(const RowMatrixXd& images, const Eigen::VectorXd& text, int64_t views,
                          uint64_t seed) {
    if (images.cols() != text.size()) {
        throw Error("CLIP-S: image embeddings have " + std::to_string(images.cols()) +
                    " dimensions, the text embedding " + std::to_string(text.size()));
    }
    if (images.rows() == 0 || views <= 0) throw Error("CLIP-S: no views");
    // The first `views` of a seeded Fisher–Yates shuffle (mt19937_64 output is specified bit for bit).
    std::vector<int64_t> idx(static_cast<size_t>(images.rows()));
    std::iota(idx.begin(), idx.end(), 0);
    std::mt19937_64 rng(seed);
    const int64_t k = std::min<int64_t>(views, images.rows());
    for (int64_t i = 0; i < k && i + 1 < images.rows(); ++i) {
        const int64_t j = i + static_cast<int64_t>(rng() % static_cast<uint64_t>(images.rows() - i));
        std::swap(idx[static_cast<size_t>(i)], idx[static_cast<size_t>(j)]);
    }
    idx.resize(static_cast<size_t>(k));
    ClipScoreResult r;
    for (int64_t v : idx) r.score += Cosine(images.row(v).transpose(), text);
    r.score *= 100.0 / static_cast<double>(k);
    r.views = idx;
    return r;
}

double ClipImageSimilarity(const RowMatrixXd& a, const RowMatrixXd& b) {
    if (a.rows() != b.rows() || a.cols() != b.cols() || a.rows() == 0) {
        throw Error("CLIP-Image: render sets differ in shape (" + std::to_string(a.rows()) + "×" +
                    std::to_string(a.cols()) + " vs " + std::to_string(b.rows()) + "×" +
                    std::to_string(b.cols()) + ")");
    }
    double s = 0;
    for (int64_t v = 0; v < a.rows(); ++v) s += Cosine(a.row(v).transpose(), b.row(v).transpose());
    return s / static_cast<double>(a.rows());
}

double ClipDirectionalSimilarity(const RowMatrixXd& src_images, const RowMatrixXd& edit_images,
                                 const Eigen::VectorXd& src_text, const Eigen::VectorXd& edit_text) {
    if (src_images.rows() != edit_images.rows() || src_images.cols() != edit_images.cols() ||
        src_images.cols() != src_text.size() || src_text.size() != edit_text.size() ||
        src_images.rows() == 0) {
        throw Error("CLIP-DS: source and edited embeddings differ in shape");
    }
    const Eigen::VectorXd dt = edit_text - src_text;
    double s = 0;
    for (int64_t v = 0; v < src_images.rows(); ++v) {
        s += Cosine((edit_images.row(v) - src_images.row(v)).transpose(), dt);
    }
    return s / static_cast<double>(src_images.rows());
}

}  // namespace gh::eval
