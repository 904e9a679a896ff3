// The text-to-motion protocol metrics of Guo et al. 2022 (HumanML3D / T2M, "Generating Diverse and Natural 3D
// Human Motions from Text", §5): diversity, multimodality, R-precision and the matching score, computed on
// evaluator embeddings (or our pose features).
#pragma once

#include <cstdint>
#include <vector>

#include "eval/fid.h"

namespace gh::eval {

// Mean Euclidean distance over `times` random pairs (two draws without replacement, seeded). With fewer than
// `times` samples, N pairs are used (T2M asserts N > times; we degrade instead and report the count).
struct DiversityResult {
    double value = 0;
    int64_t pairs = 0;
};
DiversityResult Diversity(const RowMatrixXd& x, int64_t times, uint64_t seed);

// Per text (rows sharing a group id), the mean distance over `times` random pairs of its samples (two draws
// without replacement, as T2M's calculate_multimodality), averaged over texts with ≥ 2 samples.
struct MultimodalityResult {
    double value = 0;
    int64_t texts = 0;
    int64_t pairs_per_text = 0;  // the smallest count used
};
MultimodalityResult Multimodality(const RowMatrixXd& x, const std::vector<int64_t>& group, int64_t times,
                                  uint64_t seed);

// R-precision top-1..3 and matching score with batches of `batch` aligned (text_i, motion_i) pairs, as T2M's
// evaluate_matching_score: rows shuffled with `seed`, the last incomplete batch dropped (its DataLoader uses
// drop_last), Euclidean distance matrix D[i][j] = ‖text_i − motion_j‖, each text ranks the batch's motions
// and top-k counts the texts whose own motion is among the k nearest; matching score = mean D[i][i].
struct RPrecisionResult {
    double top[3] = {0, 0, 0};
    double matching_score = 0;
    int64_t batches = 0;
    int64_t batch = 0;
};
RPrecisionResult RPrecision(const RowMatrixXd& text, const RowMatrixXd& motion, int64_t batch, uint64_t seed);

}  // namespace gh::eval
