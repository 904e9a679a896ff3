// CLIP-S, CLIP-Image and CLIP directional similarity arithmetic on given embeddings, and the NPZ source.
#include "eval/clip.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <set>

#include "io/error.h"
#include "io/npz.h"
#include "scratch.h"

namespace gh::eval {
namespace {

// View v's embedding makes angle θ_v = v degrees with the text direction e0 (in the e0–e1 plane).
RowMatrixXd Views(int n) {
    RowMatrixXd x = RowMatrixXd::Zero(n, 4);
    for (int v = 0; v < n; ++v) {
        const double a = v * M_PI / 180.0;
        x(v, 0) = 2.0 * std::cos(a);  // norms differ from 1: cosine must normalise
        x(v, 1) = 2.0 * std::sin(a);
    }
    return x;
}

TEST(ClipScore, HundredTimesMeanCosineOverSampledViews) {
    const RowMatrixXd images = Views(120);
    const Eigen::VectorXd text = Eigen::Vector4d(0.5, 0, 0, 0);
    const ClipScoreResult r = ClipScore(images, text, 10, 42);
    ASSERT_EQ(r.views.size(), 10u);
    EXPECT_EQ(std::set<int64_t>(r.views.begin(), r.views.end()).size(), 10u);  // without replacement
    double expected = 0;
    for (int64_t v : r.views) expected += std::cos(v * M_PI / 180.0);
    EXPECT_NEAR(r.score, 100.0 * expected / 10, 1e-10);
    EXPECT_EQ(ClipScore(images, text, 10, 42).views, r.views);
    EXPECT_NE(ClipScore(images, text, 10, 43).views, r.views);
    // Aligned views score 100; all views when asking for more than there are.
    EXPECT_NEAR(ClipScore(images.topRows(1), text, 10, 0).score, 100.0, 1e-12);
    EXPECT_THROW(ClipScore(images, Eigen::Vector3d(1, 0, 0), 10, 0), Error);
}

TEST(ClipImage, MeanCosineViewByView) {
    const RowMatrixXd a = Views(90);
    EXPECT_NEAR(ClipImageSimilarity(a, 3.0 * a), 1.0, 1e-12);
    RowMatrixXd b = RowMatrixXd::Zero(90, 4);
    b.col(2).setOnes();
    EXPECT_NEAR(ClipImageSimilarity(a, b), 0.0, 1e-12);
    EXPECT_THROW(ClipImageSimilarity(a, a.topRows(10)), Error);
}

TEST(ClipDirectional, EditAlongTheTextDirectionIsOne) {
    const RowMatrixXd src = Views(20);
    const Eigen::VectorXd t_src = Eigen::Vector4d(1, 0, 0, 0), t_edit = Eigen::Vector4d(1, 0, 1, 1);
    RowMatrixXd edit = src, away = src, mixed = src;
    edit.rightCols(2).array() += 0.3;  // moves along (t_edit − t_src) = (0,0,1,1)
    away.rightCols(2).array() -= 0.3;
    mixed.col(2).array() += 0.3;  // half of the direction: cos 45°
    EXPECT_NEAR(ClipDirectionalSimilarity(src, edit, t_src, t_edit), 1.0, 1e-12);
    EXPECT_NEAR(ClipDirectionalSimilarity(src, away, t_src, t_edit), -1.0, 1e-12);
    EXPECT_NEAR(ClipDirectionalSimilarity(src, mixed, t_src, t_edit), std::sqrt(0.5), 1e-12);
}

TEST(NpzEmbeddingSource, ReadsImagesAndLooksUpPromptsByText) {
    const std::string dir = gh::test::ScratchDir("eval_clip").string();
    const std::string images = dir + "/eval_views.npz", texts = dir + "/eval_texts.npz";
    io::Npz iv;
    iv.Set("image_embeds", io::Array::From<float>({3, 2}, {1, 0, 0, 1, 1, 1}));
    io::WriteNpz(images, iv);
    io::Npz tv;
    tv.Set("text_embeds", io::Array::From<float>({2, 2}, {1, 2, 3, 4}));
    tv.Set("prompts", io::Array::FromStrings({2}, {"a man", "a woman"}));
    io::WriteNpz(texts, tv);
    auto source = MakeNpzEmbeddingSource(texts);
    EXPECT_EQ(source->ImageEmbeddings(images).rows(), 3);
    const RowMatrixXd t = source->TextEmbeddings({"a woman"});
    ASSERT_EQ(t.rows(), 1);
    EXPECT_EQ(t(0, 1), 4.0);
    EXPECT_EQ(source->TextEmbeddings({}).rows(), 2);
    EXPECT_THROW(source->TextEmbeddings({"a dog"}), InputError);
    EXPECT_THROW(source->ImageEmbeddings(texts), InputError);  // no image_embeds there
    std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace gh::eval
