// The action inventory file and its C++ API (the parser's vocabulary): expansion of sides and mirrors, every
// part's rest, the couplings' triggers, and errors that name the file and the JSON path.
#include "motion/inventory.h"

#include <gtest/gtest.h>

#include <set>

#include "io/error.h"
#include "motion/pose.h"
#include "pose_checks.h"

namespace gh::motion {
namespace {

using testing::Inventory;

TEST(Inventory, ExpandsSidesAndMirrorsFromOneDefinition) {
    const ActionInventory& inv = Inventory();
    const int l = inv.FindPrimitive("left_arm.raise_up"), r = inv.FindPrimitive("right_arm.raise_up");
    ASSERT_GE(l, 0);
    ASSERT_GE(r, 0);
    EXPECT_EQ(inv.primitives[l].part, body::kLeftArm);
    EXPECT_EQ(inv.primitives[r].part, body::kRightArm);
    EXPECT_EQ(inv.primitives[l].side, Side::kLeft);
    EXPECT_EQ(inv.primitives[r].side, Side::kRight);
    EXPECT_EQ(inv.primitives[l].mirror, r);
    EXPECT_EQ(inv.primitives[r].mirror, l);
    EXPECT_EQ(inv.primitives[r].definition, l);
    EXPECT_EQ(inv.primitives[l].phrasings.front(), "raise the left arm");
    EXPECT_EQ(inv.primitives[r].phrasings.front(), "raise the right arm");
    // Head and torso directions mirror within the part.
    const int ll = inv.FindPrimitive("head.look_left"), lr = inv.FindPrimitive("head.look_right");
    ASSERT_GE(ll, 0);
    ASSERT_GE(lr, 0);
    EXPECT_EQ(inv.primitives[lr].part, body::kHead);
    EXPECT_EQ(inv.primitives[lr].phrasings.front(), "look to the right");
    // {other} is the opposite side.
    const int so = inv.FindPrimitive("left_leg.stand_on_other");
    ASSERT_GE(so, 0);
    EXPECT_EQ(inv.primitives[so].phrasings.front(), "stand on the right leg");
}

TEST(Inventory, EveryPartHasARestAndEveryPrimitiveItsPhrasings) {
    const ActionInventory& inv = Inventory();
    for (int p = 0; p < body::kNumParts; ++p) {
        const Primitive& rest = inv.primitives[inv.rest[p]];
        EXPECT_TRUE(rest.rest);
        EXPECT_EQ(rest.part, p);
        EXPECT_EQ(rest.name, "rest");
    }
    std::set<std::string> ids;
    for (const auto& pr : inv.primitives) {
        EXPECT_TRUE(ids.insert(pr.id).second) << pr.id;
        EXPECT_GE(pr.phrasings.size(), 2u) << pr.id;
        EXPECT_GE(pr.heldout_phrasings.size(), 1u) << pr.id;
        for (const auto& ph : pr.phrasings) EXPECT_EQ(ph.find('{'), std::string::npos) << ph;
        EXPECT_FALSE(pr.predicate.empty()) << pr.id;
    }
    // The issue's list of primitives, all present for both sides.
    for (const char* id :
         {"head.look_up", "head.look_down", "head.look_left", "head.look_right", "head.tilt_left", "head.nod",
          "torso.bend_forward", "torso.lean_back", "torso.lean_left", "torso.twist_right"})
        EXPECT_GE(inv.FindPrimitive(id), 0) << id;
    for (const char* side : {"left", "right"}) {
        for (const char* a : {"raise_up", "raise_forward", "stretch_side", "bend_elbow", "hand_on_hip",
                              "across_chest", "punch", "wave", "reach_down", "point", "hang_relaxed"})
            EXPECT_GE(inv.FindPrimitive(std::string(side) + "_arm." + a), 0) << side << a;
        for (const char* a : {"kick_forward", "kick_side", "kick_back", "lift_knee", "step_forward",
                              "step_back", "kneel", "squat", "stand_on_other"})
            EXPECT_GE(inv.FindPrimitive(std::string(side) + "_leg." + a), 0) << side << a;
    }
    for (const char* id :
         {"both_arms.spread_arms", "body.walk_forward_left", "body.walk_swing_arms_right",
          "body.squat_arms_forward", "body.bend_over_spread_arms", "body.crouch", "body.jump"})
        EXPECT_GE(inv.FindComposition(id), 0) << id;
}

TEST(Inventory, RightLimitsAreTheMirrorOfTheLeft) {
    const ActionInventory& inv = Inventory();
    const JointLimits& l = inv.limits[16];  // left_shoulder
    const JointLimits& r = inv.limits[17];
    EXPECT_EQ(r.lo.x(), l.lo.x());
    EXPECT_EQ(r.lo.y(), -l.hi.y());
    EXPECT_EQ(r.hi.z(), -l.lo.z());
}

TEST(Inventory, CouplingsOfARightTriggerAreMirrored) {
    const ActionInventory& inv = Inventory();
    const Coupling *left = nullptr, *right = nullptr;
    for (const auto& c : inv.couplings) {
        if (c.trigger == "left_leg.step_forward") left = &c;
        if (c.trigger == "right_leg.step_forward") right = &c;
    }
    ASSERT_TRUE(left && right);
    ASSERT_EQ(left->joints.size(), right->joints.size());
    for (size_t i = 0; i < left->joints.size(); ++i) {
        EXPECT_EQ(right->joints[i].joint, MirrorJoint(left->joints[i].joint));
        EXPECT_EQ(right->joints[i].mean, MirrorRotation(left->joints[i].mean));
    }
}

TEST(Inventory, ErrorsNameTheFileAndThePath) {
    const std::string base =
        R"({"format": "gh-actions 1", "joint_limits": {}, "verbs": {"raise": ["raises", "raising", "raised"]},
      "primitives": [{"id": "raise_up", "part": "arm", "mirror": true, "joints": {"left_knee": {"mean": [0,0,0], "spread": [0,0,0]}},
                      "phrasings": ["raise the arm"], "heldout_phrasings": []}]})";
    try {
        ParseActionInventory(base, "bad.json");
        FAIL() << "accepted a knee in an arm primitive";
    } catch (const InputError& e) {
        EXPECT_EQ(e.file(), "bad.json");
        EXPECT_EQ(e.field(), "primitives[0].joints.left_knee");
    }
    try {
        ParseActionInventory("{\"format\": \"gh-actions 1\",", "broken.json");
        FAIL();
    } catch (const InputError& e) {
        EXPECT_EQ(e.file(), "broken.json");
    }
    EXPECT_THROW(LoadActionInventory("/nonexistent/actions.json"), InputError);
}

TEST(Pose, MirrorSwapsSidesAndNegatesYZ) {
    Pose72 p{}, m{}, mm{};
    for (int i = 0; i < 72; ++i) p[i] = 0.01 * (i + 1);
    MirrorPose(p.data(), m.data());
    EXPECT_EQ(m[3 * 16 + 0], p[3 * 17 + 0]);  // left_shoulder x ← right_shoulder x
    EXPECT_EQ(m[3 * 16 + 1], -p[3 * 17 + 1]);
    EXPECT_EQ(m[3 * 0 + 2], -p[3 * 0 + 2]);  // global orient mirrored in place
    MirrorPose(m.data(), mm.data());
    EXPECT_EQ(mm, p);
    // Euler (a, b, c) mirrors to (a, -b, -c): the same as mirroring the axis-angle.
    const Eigen::Vector3d e(10, 20, -30);
    EXPECT_TRUE(EulerToAxisAngle(MirrorRotation(e)).isApprox(MirrorRotation(EulerToAxisAngle(e)), 1e-12));
}

TEST(Pose, ZUpToYUpTurnsTheAmassUpAxisIntoY) {
    EXPECT_TRUE((ZUpToYUp() * Eigen::Vector3d(0, 0, 1)).isApprox(Eigen::Vector3d(0, 1, 0), 1e-12));
    EXPECT_TRUE((ZUpToYUp() * Eigen::Vector3d(0, 1, 0)).isApprox(Eigen::Vector3d(0, 0, -1), 1e-12));
    // An AMASS body standing upright (global orient = +90° about X in the Z-up world) becomes the identity.
    EXPECT_LT(ZUpToYUpOrient(Eigen::Vector3d(M_PI / 2, 0, 0)).norm(), 1e-12);
}

}  // namespace
}  // namespace gh::motion
