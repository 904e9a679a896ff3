// CLIP-based scores on rendered views. The embeddings come from an EmbeddingSource: today NPZ files written
// by whoever ran CLIP; later a CLIP model behind the model server (DESIGN.md §6 model `clip`) implements the
// same interface, and the metrics below stay as they are.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "eval/fid.h"

namespace gh::eval {

class EmbeddingSource {
  public:
    virtual ~EmbeddingSource() = default;
    // One row per rendered view of `render_set` (a gsrender output folder for a model-backed source; for the
    // NPZ source, an .npz holding `image_embeds` (V,D)).
    virtual RowMatrixXd ImageEmbeddings(const std::string& render_set) = 0;
    // One row per prompt. The NPZ source reads `text_embeds` (D,) or (P,D) from its file; when the file has
    // `prompts` (U, (P,)) the rows are looked up by text, otherwise `prompts` empty returns every row.
    virtual RowMatrixXd TextEmbeddings(const std::vector<std::string>& prompts) = 0;
};

// Reads image embeddings from the NPZ named by each render_set, text embeddings from `text_npz`.
std::unique_ptr<EmbeddingSource> MakeNpzEmbeddingSource(std::string text_npz);

// Seeds' CLIP-S: of the V rendered views (120 azimuths at elevation 15°, radius 4), `views` are drawn without
// replacement with `seed`, and the score is 100 · mean cos(image_v, text).
struct ClipScoreResult {
    double score = 0;
    std::vector<int64_t> views;  // the indices used
};
ClipScoreResult ClipScore(const RowMatrixXd& images, const Eigen::VectorXd& text, int64_t views,
                          uint64_t seed);

// CLIP-Image (AvatarGO): mean cosine between the image embeddings of two render sets of the same cameras,
// view by view (V must match).
double ClipImageSimilarity(const RowMatrixXd& a, const RowMatrixXd& b);

// CLIP directional similarity (StyleGAN-NADA, Gal et al. 2022, Eq. 2 as a similarity): mean over views of
// cos(E_img(edit)_v − E_img(src)_v, E_txt(edit) − E_txt(src)).
double ClipDirectionalSimilarity(const RowMatrixXd& src_images, const RowMatrixXd& edit_images,
                                 const Eigen::VectorXd& src_text, const Eigen::VectorXd& edit_text);

}  // namespace gh::eval
