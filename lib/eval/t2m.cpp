#include "eval/t2m.h"

#include <algorithm>
#include <map>
#include <numeric>
#include <random>
#include <string>

#include "io/error.h"

namespace gh::eval {
namespace {

// The first k of a seeded shuffle of 0..n-1: a draw without replacement that does not depend on the library's
// distribution implementations (std::shuffle with mt19937_64 is specified bit for bit;
// uniform_int_distribution is not, so we use our own bounded draw).
std::vector<int64_t> Draw(int64_t n, int64_t k, std::mt19937_64& rng) {
    std::vector<int64_t> idx(static_cast<size_t>(n));
    std::iota(idx.begin(), idx.end(), 0);
    for (int64_t i = 0; i < k && i < n - 1; ++i) {
        const uint64_t span = static_cast<uint64_t>(n - i);
        const int64_t j = i + static_cast<int64_t>(rng() % span);  // modulo bias < 2^-40 for n < 2^24
        std::swap(idx[static_cast<size_t>(i)], idx[static_cast<size_t>(j)]);
    }
    idx.resize(static_cast<size_t>(k));
    return idx;
}

}  // namespace

DiversityResult Diversity(const RowMatrixXd& x, int64_t times, uint64_t seed) {
    if (x.rows() < 2) throw Error("diversity needs at least 2 samples, got " + std::to_string(x.rows()));
    std::mt19937_64 rng(seed);
    DiversityResult r;
    r.pairs = std::min(times, x.rows());
    const std::vector<int64_t> a = Draw(x.rows(), r.pairs, rng), b = Draw(x.rows(), r.pairs, rng);
    for (int64_t i = 0; i < r.pairs; ++i) r.value += (x.row(a[i]) - x.row(b[i])).norm();
    r.value /= static_cast<double>(r.pairs);
    return r;
}

MultimodalityResult Multimodality(const RowMatrixXd& x, const std::vector<int64_t>& group, int64_t times,
                                  uint64_t seed) {
    std::map<int64_t, std::vector<int64_t>> rows;
    for (size_t i = 0; i < group.size(); ++i) rows[group[i]].push_back(static_cast<int64_t>(i));
    std::mt19937_64 rng(seed);
    MultimodalityResult r;
    r.pairs_per_text = times;
    for (const auto& [id, members] : rows) {
        const int64_t s = static_cast<int64_t>(members.size());
        if (s < 2) continue;
        const int64_t k = std::min(times, s);
        const std::vector<int64_t> a = Draw(s, k, rng), b = Draw(s, k, rng);
        double sum = 0;
        for (int64_t i = 0; i < k; ++i) sum += (x.row(members[a[i]]) - x.row(members[b[i]])).norm();
        r.value += sum / static_cast<double>(k);
        r.pairs_per_text = std::min(r.pairs_per_text, k);
        ++r.texts;
    }
    if (r.texts == 0) throw Error("multimodality needs a text with at least 2 samples");
    r.value /= static_cast<double>(r.texts);
    return r;
}

RPrecisionResult RPrecision(const RowMatrixXd& text, const RowMatrixXd& motion, int64_t batch,
                            uint64_t seed) {
    if (text.rows() != motion.rows() || text.cols() != motion.cols()) {
        throw Error("R-precision: text embeddings " + std::to_string(text.rows()) + "×" +
                    std::to_string(text.cols()) + " do not match motion embeddings " +
                    std::to_string(motion.rows()) + "×" + std::to_string(motion.cols()));
    }
    RPrecisionResult r;
    r.batch = batch;
    r.batches = text.rows() / batch;
    if (r.batches == 0) {
        throw Error("R-precision needs at least one batch of " + std::to_string(batch) + " pairs, got " +
                    std::to_string(text.rows()));
    }
    std::mt19937_64 rng(seed);
    const std::vector<int64_t> order = Draw(text.rows(), text.rows(), rng);
    int64_t hits[3] = {0, 0, 0};
    for (int64_t b = 0; b < r.batches; ++b) {
        for (int64_t i = 0; i < batch; ++i) {
            const auto t = text.row(order[b * batch + i]);
            const double own = (t - motion.row(order[b * batch + i])).norm();
            r.matching_score += own;
            // Rank of the own motion = how many others are strictly closer (argsort's position without ties).
            int64_t closer = 0;
            for (int64_t j = 0; j < batch; ++j) {
                if (j != i && (t - motion.row(order[b * batch + j])).norm() < own) ++closer;
            }
            for (int k = 0; k < 3; ++k) hits[k] += closer <= k ? 1 : 0;
        }
    }
    const double used = static_cast<double>(r.batches * batch);
    for (int k = 0; k < 3; ++k) r.top[k] = static_cast<double>(hits[k]) / used;
    r.matching_score /= used;
    return r;
}

}  // namespace gh::eval
