// Generated poses are free of gross self-intersection, checked on the posed body mesh with Embree: no hand
// inside the torso, no knee through the other leg. A point is inside a part's sub-mesh when most rays from it
// leave through the back of that part's faces and almost none meet a front face first (the sub-meshes are
// open where parts meet, so a few rays escape).
#include <embree3/rtcore.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <vector>

#include "motion/synthetic.h"
#include "pose_checks.h"

namespace gh::motion {
namespace {

using testing::Inventory;
using testing::Model;
using testing::ToBodyPose;

class PartScene {
  public:
    PartScene(RTCDevice device, const body::RowMatrixX3d& v, const body::RowMatrixX3i& f,
              const std::vector<uint8_t>& labels, int part)
        : v_(v) {
        for (int i = 0; i < f.rows(); ++i) {
            int votes = 0;
            for (int k = 0; k < 3; ++k) votes += labels[f(i, k)] == part;
            if (votes >= 2) faces_.push_back(f.row(i));
        }
        scene_ = rtcNewScene(device);
        RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
        auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(
            g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), v.rows()));
        for (int i = 0; i < v.rows(); ++i)
            for (int c = 0; c < 3; ++c) vb[3 * i + c] = static_cast<float>(v(i, c));
        auto* ib = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
            g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), faces_.size()));
        for (size_t i = 0; i < faces_.size(); ++i)
            for (int c = 0; c < 3; ++c) ib[3 * i + c] = static_cast<unsigned>(faces_[i][c]);
        rtcCommitGeometry(g);
        rtcAttachGeometry(scene_, g);
        rtcReleaseGeometry(g);
        rtcCommitScene(scene_);
    }
    ~PartScene() { rtcReleaseScene(scene_); }

    bool Inside(const Eigen::Vector3d& p) const {
        static const std::vector<Eigen::Vector3d> dirs = [] {
            std::vector<Eigen::Vector3d> d;
            for (int a = 0; a < 3; ++a)
                for (int s : {-1, 1}) d.push_back(Eigen::Vector3d::Unit(a) * s);
            for (int x : {-1, 1})
                for (int y : {-1, 1})
                    for (int z : {-1, 1}) d.push_back(Eigen::Vector3d(x, y, z).normalized());
            return d;
        }();
        int back = 0, front = 0;
        for (const auto& d : dirs) {
            RTCIntersectContext ctx;
            rtcInitIntersectContext(&ctx);
            RTCRayHit rh{};
            rh.ray.org_x = float(p.x()), rh.ray.org_y = float(p.y()), rh.ray.org_z = float(p.z());
            rh.ray.dir_x = float(d.x()), rh.ray.dir_y = float(d.y()), rh.ray.dir_z = float(d.z());
            rh.ray.tnear = 1e-5f;
            rh.ray.tfar = 10.f;
            rh.ray.mask = 0xFFFFFFFF;
            rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
            rtcIntersect1(scene_, &ctx, &rh);
            if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
            const Eigen::Vector3i& f = faces_[rh.hit.primID];
            const Eigen::Vector3d a = v_.row(f[0]), b = v_.row(f[1]), c = v_.row(f[2]);
            const double s = (b - a).cross(c - a).dot(d);  // > 0: the ray leaves through the face's back
            (s > 0 ? back : front)++;
        }
        return back >= 9 && front <= 2;
    }

  private:
    body::RowMatrixX3d v_;
    std::vector<Eigen::Vector3i> faces_;
    RTCScene scene_ = nullptr;
};

struct Check {
    double hand_in_torso = 0;  // fraction of a hand's vertices inside the torso (worst hand)
    double knee_in_leg = 0;    // fraction of the knee-region vertices inside the other leg (worst side)
    bool spine_inside = false, front_outside = false;
};

Check CheckPose(RTCDevice device, const PoseSample& s) {
    const body::BodyModel& m = Model();
    const body::PosedBody posed = body::PoseBody(m, ToBodyPose(s, true));
    const PartScene torso(device, posed.vertices, m.faces, m.part_labels, body::kTorso);
    const PartScene lleg(device, posed.vertices, m.faces, m.part_labels, body::kLeftLeg);
    const PartScene rleg(device, posed.vertices, m.faces, m.part_labels, body::kRightLeg);
    const auto joints = posed.smpl_joints();
    Check c;
    c.spine_inside = torso.Inside(joints.row(6).transpose());
    c.front_outside = !torso.Inside(joints.row(6).transpose() + Eigen::Vector3d(0, 0, 1));
    for (int hand : {body::kLeftHand, body::kRightHand}) {
        int n = 0, in = 0;
        for (int v = 0; v < m.num_vertices(); ++v) {
            if (m.sub_labels[v] != hand) continue;
            ++n;
            in += torso.Inside(posed.vertices.row(v).transpose());
        }
        c.hand_in_torso = std::max(c.hand_in_torso, n ? double(in) / n : 0.0);
    }
    for (int side = 0; side < 2; ++side) {
        const int knee = side == 0 ? 4 : 5;
        const PartScene& other = side == 0 ? rleg : lleg;
        const int part = side == 0 ? body::kLeftLeg : body::kRightLeg;
        int n = 0, in = 0;
        for (int v = 0; v < m.num_vertices(); ++v) {
            if (m.part_labels[v] != part || (posed.vertices.row(v) - joints.row(knee)).norm() > 0.1) continue;
            ++n;
            in += other.Inside(posed.vertices.row(v).transpose());
        }
        c.knee_in_leg = std::max(c.knee_in_leg, n ? double(in) / n : 0.0);
    }
    return c;
}

TEST(Intersection, GeneratedPosesHaveNoHandInTheTorsoAndNoKneeThroughTheOtherLeg) {
    RTCDevice device = rtcNewDevice(nullptr);
    ASSERT_NE(device, nullptr);
    const ActionInventory& inv = Inventory();
    std::vector<PoseSample> samples = GenerateSplit(inv, 21, kTrain, 250);
    // Every primitive alone, at the corpus's widest body shapes too.
    for (int i = 0; i < int(inv.primitives.size()); ++i) {
        for (int k = 0; k < 3; ++k) {
            Rng rng = SampleStream(5, 0, i, k);
            PoseSample s = SampleIsolated(inv, i, rng);
            for (auto& b : s.betas) b = static_cast<float>(1.5 * rng.Symmetric());
            samples.push_back(s);
        }
    }
    double worst_hand = 0, worst_knee = 0;
    std::string worst_hand_text, worst_knee_text;
    for (const auto& s : samples) {
        const Check c = CheckPose(device, s);
        ASSERT_TRUE(c.spine_inside && c.front_outside) << "the inside test is miscalibrated";
        const std::string what = s.text.empty() ? inv.primitives[s.actions[0]].id : s.text;
        std::string ids;
        for (int a : s.actions) ids += inv.primitives[a].id + " ";
        if (getenv("GH_DEBUG_ISECT") && (c.hand_in_torso > 0.01 || c.knee_in_leg > 0.01))
            std::printf("%.3f %.3f %s\n", c.hand_in_torso, c.knee_in_leg, (ids + "| " + s.text).c_str());
        if (c.hand_in_torso > worst_hand) worst_hand = c.hand_in_torso, worst_hand_text = ids + "| " + s.text;
        if (c.knee_in_leg > worst_knee) worst_knee = c.knee_in_leg, worst_knee_text = ids + "| " + s.text;
    }
    std::printf("worst hand-in-torso fraction %.3f (%s)\nworst knee-in-other-leg fraction %.3f (%s)\n",
                worst_hand, worst_hand_text.c_str(), worst_knee, worst_knee_text.c_str());
    EXPECT_LT(worst_hand, 0.10) << worst_hand_text;
    EXPECT_LT(worst_knee, 0.10) << worst_knee_text;
    rtcReleaseDevice(device);
}

}  // namespace
}  // namespace gh::motion
