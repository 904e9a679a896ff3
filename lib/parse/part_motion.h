// The part-motion head: which of the six parts a prompt moves, read off all-MiniLM-L6-v2's last-layer token
// states (text::MiniLmEncoder::EncodeTokens) by a small trained network, beside what the meaning parser
// read. The rules and the inventory match say *what* a part does; the head, trained on labelled free-form
// prompts and the corpus (data/parse/labelled/, scripts/train_part_motion.py), says *whether* it moves, which
// is where hand-written rules stop generalising. Weights: data/parse/part_motion.safetensors.
// docs/tools/partparse.md, "The part-motion head".
//
//   u_t   = GELU(W1 h_t + b1)                     per token, H features
//   a_p   = softmax_t(att_p · u_t)                one attention query per part
//   f_p   = [Σ_t a_p,t u_t ; mean_t u_t ; r]      r = the meaning parser's six moving bits (0/1)
//   logit = v_p · GELU(W2_p f_p + b2_p) + c_p     > 0: part p moves
// The file holds E such heads (tensors with a leading E), trained side by side from different seeds; the
// logit is their mean.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "parse/parts.h"

namespace gh::parse {

// $GH_PART_MOTION, else $GH_DATA_DIR/parse/part_motion.safetensors, else the build's data folder; an explicit
// path must exist. Throws InputError when nothing is found.
std::string ResolvePartMotionPath(const std::string& explicit_path);

class PartMotionHead {
  public:
    using Tokens = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

    // Throws InputError naming the file and tensor for a missing tensor, a wrong shape or a non-finite
    // weight.
    static PartMotionHead Load(const std::string& path);

    // Logits (> 0: the part moves) for one prompt's token states (tokens × 384) and the meaning parser's
    // moving bits.
    std::array<float, kNumParts> Logits(const Tokens& tokens,
                                        const std::array<float, kNumParts>& parser) const;

    int members() const { return static_cast<int>(members_.size()); }
    const std::string& source() const { return source_; }

  private:
    struct Member {
        Eigen::MatrixXf w1;                         // H × 384
        Eigen::VectorXf b1;                         // H
        Eigen::MatrixXf att;                        // 6 × H
        std::array<Eigen::MatrixXf, kNumParts> w2;  // G × (2H + 6) each
        Eigen::MatrixXf b2;                         // 6 × G
        Eigen::MatrixXf v;                          // 6 × G
        Eigen::VectorXf c;                          // 6
    };
    std::string source_;
    std::vector<Member> members_;  // an ensemble: the logits are the members' mean
};

}  // namespace gh::parse
