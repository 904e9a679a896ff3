// Feature sets for the distribution metrics: external embeddings read from an NPZ (a T2M / TMR evaluator's
// `features`), or the built-in pose features computed from pose.npz (so FID works without an evaluator).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "body/body_model.h"
#include "eval/fid.h"
#include "io/npz.h"

namespace gh::eval {

// The SMPL joints of each part, P order (DESIGN.md §3, LGTM's partition of HumanML3D).
extern const std::array<std::vector<int>, body::kNumParts> kPartJoints;

struct FeatureSet {
    std::string source;          // file, for messages
    std::string key;             // the NPZ key the features came from
    std::string kind;            // "features" (external), "poses" or "joints" (built-in pose features)
    RowMatrixXd x;               // N×D
    std::vector<int64_t> group;  // per row: the text it was generated from (multimodality), empty if unknown
    bool joint_layout() const { return kind != "features"; }  // columns are 24 joints × xyz
};

// Built-in pose features: the 24 SMPL joint positions relative to the pelvis (72 values, joint-major), posed
// with zero betas and zero translation — shape-independent, so FID compares poses and not body sizes — and
// the global orientation kept (a lying pose differs from a standing one).
RowMatrixXd PoseFeatures(const std::vector<body::BodyPose>& poses, const body::BodyModel& model);

// Joint positions (N,24,3) → the same root-relative layout.
RowMatrixXd RootRelativeJoints(const std::vector<double>& joints, int64_t n);

// The columns of a joint-layout feature matrix that belong to `joints` (3 per joint).
RowMatrixXd SelectJoints(const RowMatrixXd& x, const std::vector<int>& joints);

// Reads the feature set from `npz`. `key` empty: `features` if present, else `poses`. Accepted layouts:
// `features` or any other key (N,D) float, or (T,S,D) — T texts × S samples, which also sets `group`;
// `poses` (N,72)/(N,156) through the body model at `body_path` (ResolveBodyModelPath's search when empty);
// `joints` (N,24,3). Non-finite values throw InputError naming the file and the key. A (N,) `text_ids` key,
// when present, sets `group`.
FeatureSet LoadFeatureSet(const io::Npz& npz, const std::string& key, const std::string& body_path);

}  // namespace gh::eval
