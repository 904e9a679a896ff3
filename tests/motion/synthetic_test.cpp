// The embedded corpus generator: joint limits, one FK predicate per primitive, exact mirrors, the relaxed
// rest, the couplings, sentence/part-text consistency, split separation and determinism (seed, threads).
#include "motion/synthetic.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <functional>
#include <map>
#include <set>

#include "pose_checks.h"

namespace gh::motion {
namespace {

using testing::Inventory;
using testing::Model;
using testing::ToBodyPose;

// FK of a sample: the 24 joint positions and world rotations.
struct Fk {
    body::RowMatrixX3d j;               // 24×3
    std::array<Eigen::Matrix3d, 24> g;  // world rotation per joint
    Eigen::Vector3d P(int k) const { return j.row(k).transpose(); }
};

Fk Forward(const PoseSample& s) {
    const body::PosedBody posed = body::PoseBody(Model(), ToBodyPose(s, false));
    Fk f;
    f.j = posed.smpl_joints();
    for (int k = 0; k < 24; ++k) {
        const Eigen::Vector3d aa(s.pose[3 * k], s.pose[3 * k + 1], s.pose[3 * k + 2]);
        const Eigen::Matrix3d local = body::AxisAngleToMatrix(aa);
        f.g[k] = k == 0 ? local : f.g[body::kSmplParents[k]] * local;
    }
    return f;
}

double Angle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
    const Eigen::Vector3d u = (b - a).normalized(), v = (c - b).normalized();
    return std::acos(std::clamp(u.dot(v), -1.0, 1.0)) * 180 / M_PI;
}

enum J {
    kPelvis = 0,
    kLHip = 1,
    kRHip = 2,
    kSpine1 = 3,
    kLKnee = 4,
    kSpine3 = 9,
    kLAnkle = 7,
    kRAnkle = 8,
    kNeck = 12,
    kHead = 15,
    kLShoulder = 16,
    kLElbow = 18,
    kLWrist = 20
};

// One predicate per primitive, written for the left side / left direction; right-side samples are mirrored
// back first (the mirror of a right sample is a left sample), which also checks the mirroring.
using Predicate = std::function<std::string(const Fk&)>;
std::string Need(bool ok, const std::string& what) { return ok ? "" : what; }

const std::map<std::string, Predicate>& Predicates() {
    static const std::map<std::string, Predicate> p = {
        {"head.rest",
         [](const Fk& f) {
             return Need((f.g[kHead] * Eigen::Vector3d::UnitZ()).z() > std::cos(20 * M_PI / 180),
                         "face not forward");
         }},
        {"head.look_up",
         [](const Fk& f) { return Need((f.g[kHead] * Eigen::Vector3d::UnitZ()).y() > 0.35, "face not up"); }},
        {"head.look_down",
         [](const Fk& f) {
             return Need((f.g[kHead] * Eigen::Vector3d::UnitZ()).y() < -0.35, "face not down");
         }},
        {"head.look_left",
         [](const Fk& f) {
             return Need((f.g[kHead] * Eigen::Vector3d::UnitZ()).x() > 0.5, "face not toward +X");
         }},
        {"head.tilt_left",
         [](const Fk& f) {
             return Need((f.g[kHead] * Eigen::Vector3d::UnitY()).x() > 0.25, "head not tilted to +X");
         }},
        {"head.nod",
         [](const Fk& f) {
             return Need((f.g[kHead] * Eigen::Vector3d::UnitZ()).y() < -0.25, "chin not down");
         }},
        {"left_arm.rest",
         [](const Fk& f) {
             const Eigen::Vector3d w = f.P(kLWrist), h = f.P(kLHip);
             return Need(
                 w.y() < f.P(kSpine1).y() && w.x() > h.x() && Angle(f.P(kLShoulder), f.P(kLElbow), w) < 25,
                 "arm not hanging at the side");
         }},
        {"left_arm.raise_up",
         [](const Fk& f) { return Need(f.P(kLWrist).y() > f.P(kHead).y(), "wrist not above the head"); }},
        {"left_arm.raise_forward",
         [](const Fk& f) {
             const Eigen::Vector3d d = f.P(kLWrist) - f.P(kLShoulder);
             return Need(d.z() > 0.3 && d.y() > -0.15, "wrist not forward at shoulder height");
         }},
        {"left_arm.stretch_side",
         [](const Fk& f) {
             const Eigen::Vector3d d = f.P(kLWrist) - f.P(kLShoulder);
             return Need(d.x() > 0.35 && std::abs(d.y()) < 0.15, "arm not out to the side");
         }},
        {"left_arm.bend_elbow",
         [](const Fk& f) {
             return Need(Angle(f.P(kLShoulder), f.P(kLElbow), f.P(kLWrist)) > 60 &&
                             f.P(kLWrist).z() > f.P(kLElbow).z() + 0.1,
                         "elbow not bent forward");
         }},
        {"left_arm.hand_on_hip",
         [](const Fk& f) {
             return Need((f.P(kLWrist) - f.P(kLHip)).norm() < 0.3 && f.P(kLWrist).x() > f.P(kLHip).x() &&
                             f.P(kLElbow).x() > f.P(kLShoulder).x() + 0.1,
                         "hand not at the hip with the elbow out");
         }},
        {"left_arm.across_chest",
         [](const Fk& f) {
             return Need(
                 f.P(kLWrist).x() < f.P(kSpine3).x() + 0.02 && f.P(kLWrist).z() > f.P(kSpine3).z() + 0.12,
                 "wrist not across the chest");
         }},
        {"left_arm.punch",
         [](const Fk& f) {
             const Eigen::Vector3d d = f.P(kLWrist) - f.P(kLShoulder);
             return Need(d.z() > 0.4 && std::abs(d.y()) < 0.15, "fist not forward at shoulder height");
         }},
        {"left_arm.wave",
         [](const Fk& f) {
             return Need(
                 f.P(kLWrist).y() > f.P(kLElbow).y() + 0.12 && f.P(kLElbow).y() > f.P(kLShoulder).y() - 0.1,
                 "forearm not up");
         }},
        {"left_arm.reach_down",
         [](const Fk& f) {
             return Need(f.P(kLWrist).y() < f.P(kLHip).y() + 0.01 &&
                             Angle(f.P(kLShoulder), f.P(kLElbow), f.P(kLWrist)) < 12 &&
                             std::abs(f.P(kLWrist).x() - f.P(kLShoulder).x()) < 0.1,
                         "arm not straight down");
         }},
        {"left_arm.point",
         [](const Fk& f) {
             const Eigen::Vector3d d = f.P(kLWrist) - f.P(kLShoulder);
             return Need(d.z() > 0.2 && std::abs(d.y()) < 0.2 &&
                             Angle(f.P(kLShoulder), f.P(kLElbow), f.P(kLWrist)) < 15,
                         "arm not pointing forward");
         }},
        {"left_arm.hang_relaxed",
         [](const Fk& f) {
             return Need(f.P(kLWrist).y() < f.P(kLShoulder).y() - 0.35 &&
                             Angle(f.P(kLShoulder), f.P(kLElbow), f.P(kLWrist)) < 35,
                         "arm not hanging");
         }},
        {"left_arm.swing_forward",
         [](const Fk& f) { return Need(f.P(kLWrist).z() > f.P(kLShoulder).z() + 0.1, "arm not forward"); }},
        {"left_arm.swing_back",
         [](const Fk& f) { return Need(f.P(kLWrist).z() < f.P(kLShoulder).z() - 0.08, "arm not back"); }},
        {"torso.rest",
         [](const Fk& f) {
             return Need((f.P(kNeck) - f.P(kPelvis)).normalized().y() > std::cos(15 * M_PI / 180),
                         "not upright");
         }},
        {"torso.bend_forward",
         [](const Fk& f) {
             return Need((f.P(kNeck) - f.P(kPelvis)).normalized().z() > 0.45, "not bent forward");
         }},
        {"torso.lean_back",
         [](const Fk& f) {
             return Need((f.P(kNeck) - f.P(kPelvis)).normalized().z() < -0.15, "not leaning back");
         }},
        {"torso.lean_left",
         [](const Fk& f) {
             return Need((f.P(kNeck) - f.P(kPelvis)).normalized().x() > 0.15, "not leaning to +X");
         }},
        {"torso.twist_left",
         [](const Fk& f) {
             return Need((f.g[kSpine3] * Eigen::Vector3d::UnitZ()).x() > 0.35, "chest not turned to +X");
         }},
        {"left_leg.rest",
         [](const Fk& f) {
             return Need(
                 f.P(kLAnkle).y() < f.P(kLHip).y() - 0.7 && Angle(f.P(kLHip), f.P(kLKnee), f.P(kLAnkle)) < 25,
                 "leg not straight");
         }},
        {"left_leg.kick_forward",
         [](const Fk& f) {
             return Need(f.P(kLAnkle).z() > f.P(kLHip).z() + 0.3, "ankle not in front of the hip");
         }},
        {"left_leg.kick_side",
         [](const Fk& f) { return Need(f.P(kLAnkle).x() > f.P(kLHip).x() + 0.3, "ankle not out to +X"); }},
        {"left_leg.kick_back",
         [](const Fk& f) {
             return Need(f.P(kLAnkle).z() < f.P(kLHip).z() - 0.2, "ankle not behind the hip");
         }},
        {"left_leg.lift_knee",
         [](const Fk& f) {
             return Need(f.P(kLKnee).y() > f.P(kLHip).y() - 0.1 && f.P(kLKnee).z() > f.P(kLHip).z() + 0.25,
                         "knee not up");
         }},
        {"left_leg.step_forward",
         [](const Fk& f) {
             return Need(f.P(kLAnkle).z() > f.P(kLHip).z() + 0.15 && f.P(kLAnkle).y() < f.P(kLKnee).y(),
                         "no step forward");
         }},
        {"left_leg.step_back",
         [](const Fk& f) { return Need(f.P(kLAnkle).z() < f.P(kLHip).z() - 0.1, "no step back"); }},
        {"left_leg.kneel",
         [](const Fk& f) {
             return Need(Angle(f.P(kLHip), f.P(kLKnee), f.P(kLAnkle)) > 70 &&
                             f.P(kLAnkle).z() < f.P(kLKnee).z() - 0.25,
                         "not kneeling");
         }},
        {"left_leg.squat",
         [](const Fk& f) {
             return Need(
                 Angle(f.P(kLHip), f.P(kLKnee), f.P(kLAnkle)) > 90 && f.P(kLKnee).z() > f.P(kLHip).z() + 0.2,
                 "not squatting");
         }},
        {"left_leg.stand_on_other",
         [](const Fk& f) { return Need(f.P(kLAnkle).y() > f.P(kRAnkle).y() + 0.15, "foot not lifted"); }},
        {"left_leg.bend_knee",
         [](const Fk& f) {
             const double a = Angle(f.P(kLHip), f.P(kLKnee), f.P(kLAnkle));
             return Need(a > 30 && a < 80, "knee not bent 30-80 degrees");
         }},
    };
    return p;
}

TEST(Synthetic, EveryPrimitiveSatisfiesItsPredicateThroughFk) {
    const ActionInventory& inv = Inventory();
    int checked = 0;
    for (int i = 0; i < int(inv.primitives.size()); ++i) {
        const Primitive& pr = inv.primitives[i];
        const std::string left_id = pr.mirrored ? inv.primitives[pr.mirror].id : pr.id;
        auto it = Predicates().find(left_id);
        ASSERT_NE(it, Predicates().end()) << "no predicate for " << left_id;
        for (int k = 0; k < 60; ++k) {
            Rng rng = SampleStream(7, 0, k, i);
            PoseSample s = SampleIsolated(inv, i, rng);
            if (pr.mirrored) MirrorPose(s.pose.data(), s.pose.data());
            const std::string why = it->second(Forward(s));
            ASSERT_EQ(why, "") << pr.id << " sample " << k;
        }
        ++checked;
    }
    EXPECT_EQ(checked, int(inv.primitives.size()));
}

TEST(Synthetic, RestIsTheRelaxedStandingPoseNotTheTPose) {
    const ActionInventory& inv = Inventory();
    Rng rng(1);
    const PoseSample s = SampleIsolated(inv, inv.rest[0], rng);
    for (int p = 0; p < 6; ++p) EXPECT_EQ(s.actions[p], inv.rest[p]);
    // Shoulders lowered 70–80° from the T-pose (collar + shoulder about Z), elbows nearly straight.
    const double lowered = -(s.euler[3 * 13 + 2] + s.euler[3 * 16 + 2]);
    EXPECT_GT(lowered, 66);
    EXPECT_LT(lowered, 82);
    EXPECT_GT(s.euler[3 * 14 + 2] + s.euler[3 * 17 + 2], 66);
    const Fk f = Forward(s);
    EXPECT_LT(f.P(kLWrist).y(), f.P(kSpine1).y());
}

TEST(Synthetic, MirrorPairsFedOneStreamAreExactMirrors) {
    const ActionInventory& inv = Inventory();
    for (int i = 0; i < int(inv.primitives.size()); ++i) {
        const Primitive& pr = inv.primitives[i];
        if (pr.mirrored || pr.mirror == i) continue;
        PoseSample a, b;
        Rng ra(99 + i), rb(99 + i);
        SamplePart(inv, pr.part, i, ra, nullptr, &a);
        SamplePart(inv, inv.primitives[pr.mirror].part, pr.mirror, rb, nullptr, &b);
        std::array<float, 72> m;
        MirrorPose(a.pose.data(), m.data());
        for (int j : PartJoints(inv.primitives[pr.mirror].part)) {
            for (int c = 0; c < 3; ++c) EXPECT_EQ(b.pose[3 * j + c], m[3 * j + c]) << pr.id << " joint " << j;
        }
    }
}

TEST(Synthetic, EveryGeneratedPoseIsWithinTheJointLimits) {
    const ActionInventory& inv = Inventory();
    for (int split = 0; split < 3; ++split) {
        const auto samples = GenerateSplit(inv, 3, split, 3000);
        for (const auto& s : samples) {
            for (int j = 0; j < 24; ++j) {
                const Eigen::Vector3d e(s.euler[3 * j], s.euler[3 * j + 1], s.euler[3 * j + 2]);
                const JointLimits& l = inv.limits[j];
                ASSERT_TRUE((e.array() >= l.lo.array() - 1e-9).all() &&
                            (e.array() <= l.hi.array() + 1e-9).all())
                    << s.text << ": " << body::kSmplJointNames[j] << " " << e.transpose();
                // The stored axis-angle is that Euler rotation.
                const Eigen::Vector3d aa(s.pose[3 * j], s.pose[3 * j + 1], s.pose[3 * j + 2]);
                ASSERT_TRUE(body::AxisAngleToMatrix(aa).isApprox(EulerToMatrix(e), 1e-5))
                    << body::kSmplJointNames[j];
            }
            for (float b : s.betas) ASSERT_LE(std::abs(b), 1.5f);
        }
    }
}

TEST(Synthetic, SentencesAndPartTextsAgreeWithTheActions) {
    const ActionInventory& inv = Inventory();
    const auto samples = GenerateSplit(inv, 5, kTrain, 2000);
    std::set<std::string> comps;
    int couplings = 0, with_rest = 0, imperative = 0, roles = 0;
    for (const auto& s : samples) {
        ASSERT_FALSE(s.text.empty());
        int moving = 0;
        for (int p = 0; p < 6; ++p) {
            const bool rest = s.actions[p] == inv.rest[p];
            EXPECT_EQ(rest, s.part_texts[p] == "do nothing") << s.text;
            EXPECT_EQ(inv.primitives[s.actions[p]].part, p);
            moving += !rest;
            if (!rest && s.composition.empty()) {
                // A part clause's ground truth is one of that primitive's phrasings, expanded.
                const Primitive& pr = inv.primitives[s.actions[p]];
                EXPECT_NE(std::find(pr.phrasings.begin(), pr.phrasings.end(), s.part_texts[p]),
                          pr.phrasings.end())
                    << s.part_texts[p];
            }
        }
        if (s.composition.empty()) {
            EXPECT_GE(moving, 1) << s.text;
        }
        if (!s.composition.empty()) comps.insert(s.composition);
        couplings += !s.couplings.empty();
        with_rest += s.text.find(" with ") != std::string::npos;
        imperative += s.text.find("your") != std::string::npos;
        roles += s.text.find("Spiderman") != std::string::npos || s.text.find(" coat") != std::string::npos;
    }
    EXPECT_GT(comps.size(), 10u);
    EXPECT_GT(couplings, 200);
    EXPECT_GT(with_rest, 100);
    EXPECT_GT(imperative, 50);
    EXPECT_GT(roles, 10);
}

TEST(Synthetic, CouplingsMoveOnlyRestPartsAndKeepTheirTexts) {
    const ActionInventory& inv = Inventory();
    const int kick = inv.FindPrimitive("left_leg.kick_forward");
    const auto samples = GenerateSplit(inv, 11, kTrain, 4000);
    int seen = 0;
    for (const auto& s : samples) {
        // (An explicit rest, "with the back straight", keeps the part still: no coupling.)
        const bool explicit_rest = s.text.find(" with the back") != std::string::npos ||
                                   s.text.find(" with the body") != std::string::npos ||
                                   s.text.find("back straight") != std::string::npos ||
                                   s.text.find("body upright") != std::string::npos;
        if (s.actions[body::kLeftLeg] != kick || s.actions[body::kTorso] != inv.rest[body::kTorso] ||
            explicit_rest)
            continue;
        ++seen;
        // A forward kick leans the torso back (spine x < 0 in sum) while its part text stays "do nothing".
        EXPECT_EQ(s.part_texts[body::kTorso], "do nothing");
        EXPECT_LT(s.euler[3 * 3] + s.euler[3 * 6] + s.euler[3 * 9], -8) << s.text;
        EXPECT_NE(std::find(s.couplings.begin(), s.couplings.end(), "kick_forward_balance"),
                  s.couplings.end());
    }
    EXPECT_GT(seen, 5);
    // Walking swings the arm opposite the forward leg forward.
    const int walk = inv.FindComposition("body.walk_forward_left");
    int walks = 0;
    for (const auto& s : samples) {
        if (s.composition != inv.compositions[walk].id ||
            s.actions[body::kRightArm] != inv.rest[body::kRightArm] ||
            s.actions[body::kTorso] != inv.rest[body::kTorso] ||
            s.couplings != std::vector<std::string>{"walk_arm_swing"})
            continue;
        ++walks;
        const Fk f = Forward(s);
        EXPECT_GT(f.P(21).z(), f.P(17).z() + 0.05) << s.text;  // right wrist ahead of the right shoulder
    }
    EXPECT_GT(walks, 0);
}

TEST(Synthetic, SplitsDoNotOverlap) {
    const ActionInventory& inv = Inventory();
    const auto train = GenerateSplit(inv, 0, kTrain, 20000);
    const auto val = GenerateSplit(inv, 0, kVal, 2000);
    const auto test = GenerateSplit(inv, 0, kTest, 2000);
    std::set<std::string> train_texts, heldout;
    for (const auto& p : inv.primitives)
        heldout.insert(p.heldout_phrasings.begin(), p.heldout_phrasings.end());
    for (const auto& s : train) {
        train_texts.insert(s.text);
        EXPECT_EQ(s.heldout, 0);
        for (const auto& t : s.part_texts) EXPECT_EQ(heldout.count(t), 0u) << t;
    }
    int overlap_val = 0, overlap_test = 0, combos = 0, phrasings = 0;
    for (const auto& s : val) overlap_val += train_texts.count(s.text);
    for (const auto& s : test) {
        overlap_test += train_texts.count(s.text);
        combos += (s.heldout & kHeldoutCombination) != 0;
        phrasings += (s.heldout & kHeldoutPhrasing) != 0;
    }
    EXPECT_EQ(overlap_val, 0);
    EXPECT_EQ(overlap_test, 0);
    EXPECT_GE(combos, 900);
    EXPECT_EQ(phrasings, 1000);
}

TEST(Synthetic, DeterministicForASeedAndIndependentOfThreads) {
    const ActionInventory& inv = Inventory();
    std::vector<PoseSample> one, many;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        one = GenerateSplit(inv, 42, kTrain, 3000);
    }
    many = GenerateSplit(inv, 42, kTrain, 3000);
    const auto other = GenerateSplit(inv, 43, kTrain, 3000);
    int same_as_other = 0;
    for (size_t i = 0; i < one.size(); ++i) {
        ASSERT_EQ(one[i].text, many[i].text);
        ASSERT_EQ(one[i].pose, many[i].pose);
        ASSERT_EQ(one[i].betas, many[i].betas);
        ASSERT_EQ(one[i].part_texts, many[i].part_texts);
        same_as_other += one[i].pose == other[i].pose;
    }
    EXPECT_EQ(same_as_other, 0);
    // A sample does not depend on how many were asked for.
    const PoseSample s = GenerateSample(inv, 42, kTrain, 2999);
    EXPECT_EQ(s.pose, one[2999].pose);
}

}  // namespace
}  // namespace gh::motion
