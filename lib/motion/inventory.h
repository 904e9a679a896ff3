// The action inventory (data/motion/actions.json): every per-part primitive, whole-body action and
// composition of the embedded choreography corpus, with the SMPL joints each drives, their joint-angle
// distributions and limits, the biomechanical couplings, and the phrasings. It is the corpus generator's
// source and the vocabulary the parser matches clauses against. Schema: docs/formats.md ("actions.json").
#pragma once

#include <Eigen/Core>
#include <array>
#include <map>
#include <string>
#include <vector>

#include "body/body_model.h"

namespace gh::motion {

enum class Side { kNone = 0, kLeft, kRight };
const char* SideName(Side side);  // "", "left", "right"

// One joint's distribution: Euler angles in degrees, R = Rz(z)·Ry(y)·Rx(x) in the parent's rest frame; a
// sample is mean + spread·u per component, u uniform in [-1, 1].
struct JointDistribution {
    int joint = 0;  // SMPL joint index, as named in the file (the definition side)
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    Eigen::Vector3d spread = Eigen::Vector3d::Zero();
};

// Per-component hard limits of a joint in its own side's frame (degrees, same Euler convention).
struct JointLimits {
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(-180);
    Eigen::Vector3d hi = Eigen::Vector3d::Constant(180);
};

// A per-part primitive, expanded: the file defines the left side (or "left" direction for head and torso);
// the right variant is its mirror (MirrorPose), with {side} and {other} swapped in every phrasing.
struct Primitive {
    std::string id;           // "left_arm.raise_up", "head.look_left", "torso.rest"
    std::string name;         // the part-free name: "raise_up", "look_left", "rest"
    std::string base_id;      // as in the file: "raise_up", "look_{side}"
    int part = 0;             // body::Part, P order
    Side side = Side::kNone;  // the arm/leg it drives, or the direction of a sided head/torso action
    bool rest = false;        // the part's "do nothing" (relaxed standing) entry
    bool mirrored = false;    // generated from `definition` by mirroring
    int definition = -1;      // index of the unmirrored primitive (itself when not mirrored)
    int mirror = -1;          // index of the mirror image (itself for unsided primitives)
    // Phrasings expanded for this side with "the" as the determiner ("raise the left arm"): the part texts.
    std::vector<std::string> phrasings;
    std::vector<std::string> heldout_phrasings;    // used only in the test split
    std::vector<std::string> with_phrasings;       // rest only: "with the left arm at the side"
    std::vector<std::string> both_with_phrasings;  // rest of arms/legs: "with the arms at the sides"
    // The same with {poss} kept, for sentence generation.
    std::vector<std::string> phrasing_templates, heldout_templates, with_templates, both_with_templates;
    // The definition's joints (joint indices of the definition side); the part's other joints use its rest.
    std::vector<JointDistribution> joints;
    std::string predicate;  // what its poses satisfy, in words (tests/motion check each through FK)
};

// Whole-body actions and multi-part compositions ("spread the arms", "walk forward", "squat").
struct Composition {
    std::string id;    // "both_arms.spread_arms", "body.walk_forward_left"
    std::string name;  // "spread_arms", "walk_forward_left"
    std::string part;  // "both_arms" or "body"
    Side side = Side::kNone;
    bool mirrored = false;
    int mirror = -1;
    std::array<int, body::kNumParts> parts;  // primitive index per part; the part's rest where unused
    std::vector<std::string> phrasings, heldout_phrasings;           // expanded with "the"
    std::vector<std::string> phrasing_templates, heldout_templates;  // with {poss}
};

// A pose offset that a trigger implies for the parts its text does not mention; applied only to parts at
// rest.
struct Coupling {
    std::string id;       // "kick_forward_balance" (mirrored ones keep the id)
    std::string trigger;  // primitive or composition id: "left_leg.kick_forward", "body.jump"
    bool once = false;    // apply at most once per sample even when both sides trigger it
    std::vector<JointDistribution> joints;  // world-side joints (already mirrored for a right-side trigger)
    std::string why;
};

struct ActionInventory {
    std::string source;
    std::array<JointLimits, body::kNumSmplJoints> limits;     // per joint in its own side's frame
    std::map<std::string, std::array<std::string, 3>> verbs;  // base → third person, -ing, past
    std::vector<Primitive> primitives;
    std::vector<Composition> compositions;
    std::vector<Coupling> couplings;
    std::array<int, body::kNumParts> rest{};  // the rest primitive of each part

    int FindPrimitive(const std::string& id) const;    // -1 when absent
    int FindComposition(const std::string& id) const;  // -1 when absent
};

// The SMPL joints of a part (DESIGN §3), and the left/right swap of a joint (itself for centre joints).
const std::vector<int>& PartJoints(int part);
int MirrorJoint(int joint);
int MirrorPart(int part);
int SmplJointIndex(const std::string& name);  // -1 when unknown

// Parses actions.json text; `source` names it in errors. Throws InputError(source, JSON path, reason).
ActionInventory ParseActionInventory(const std::string& json_text, const std::string& source);
// The explicit path, else $GH_ACTIONS, else motion/actions.json in the data folder (io::ResolveDataPath).
std::string ResolveActionInventoryPath(const std::string& explicit_path);
ActionInventory LoadActionInventory(const std::string& path = "");

// Fills a phrasing template: {side} / {other} for `side` ("left" / "right"), {poss} with `poss`.
std::string ExpandTemplate(const std::string& templ, Side side, const std::string& poss);

}  // namespace gh::motion
