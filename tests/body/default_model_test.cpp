// Checks on the shipped free body model (data/body/anny_smpl.npz): the LBS golden file from the smplx package
// (scripts/make_lbs_golden.py) and sane part labels.
#include <CGAL/Orthogonal_k_neighbor_search.h>
#include <CGAL/Search_traits_3.h>
#include <CGAL/Simple_cartesian.h>
#include <gtest/gtest.h>

#include <algorithm>

#include "body/body_model.h"
#include "body/pose_io.h"
#include "io/npz.h"

namespace gh::body {
namespace {

const std::string kModel = std::string(GH_DATA_DIR) + "/body/anny_smpl.npz";
const std::string kGolden = std::string(GH_TEST_DATA) + "/body/lbs_golden.npz";

const BodyModel& Model() {
    static const BodyModel m = LoadBodyModel(kModel);
    return m;
}

TEST(DefaultModel, IsAnSmplLayoutModelInTheProjectConventions) {
    const BodyModel& m = Model();
    EXPECT_EQ(m.kind, ModelKind::kSmpl);
    EXPECT_EQ(m.num_joints(), kNumSmplJoints);
    EXPECT_EQ(m.num_betas(), 10);
    EXPECT_GT(m.num_vertices(), 5000);
    ASSERT_EQ(m.joint_names.size(), 24u);
    for (int k = 0; k < kNumSmplJoints; ++k) EXPECT_EQ(m.joint_names[k], kSmplJointNames[k]);
    EXPECT_EQ(m.parents, std::vector<int>(kSmplParents.begin(), kSmplParents.end()));
    // Y up, facing +Z, left side +X (DESIGN.md §3); a T-pose: wrists out along ±X at shoulder height.
    RowMatrixX3d j = m.j_regressor * m.v_template;
    EXPECT_GT(j(15, 1), j(7, 1) + 1.0);
    EXPECT_GT(j(16, 0), 0.1);
    EXPECT_LT(j(17, 0), -0.1);
    EXPECT_NEAR(j(20, 1), j(16, 1), 0.08);
    EXPECT_GT(j(20, 0), j(18, 0) + 0.15);
    EXPECT_GT(m.v_template.col(2).maxCoeff(), 0.05);  // nose or toes
    // The regressor is non-negative with rows summing to one.
    EXPECT_GE(m.j_regressor.minCoeff(), 0.0);
    for (int k = 0; k < kNumSmplJoints; ++k) EXPECT_NEAR(m.j_regressor.row(k).sum(), 1.0, 1e-6);
}

TEST(DefaultModel, MatchesTheSmplxGolden) {
    io::Npz golden = io::ReadNpz(kGolden);
    std::vector<BodyPose> poses = PosesFromNpz(golden);
    std::vector<double> verts = golden.GetDoubles("vertices");
    std::vector<double> joints = golden.GetDoubles("joints");
    std::vector<int64_t> ids;
    if (golden.Has("vertex_ids"))
        ids = golden.GetInts("vertex_ids");
    else
        for (int v = 0; v < Model().num_vertices(); ++v) ids.push_back(v);
    const int64_t nv = static_cast<int64_t>(ids.size());
    ASSERT_GE(poses.size(), 5u);
    double worst_v = 0, worst_j = 0;
    for (size_t i = 0; i < poses.size(); ++i) {
        PosedBody p = PoseBody(Model(), poses[i]);
        for (int64_t a = 0; a < nv; ++a)
            for (int c = 0; c < 3; ++c)
                worst_v = std::max(worst_v, std::abs(p.vertices(ids[a], c) - verts[(i * nv + a) * 3 + c]));
        RowMatrixX3d sj = p.smpl_joints();
        for (int k = 0; k < kNumSmplJoints; ++k)
            for (int c = 0; c < 3; ++c)
                worst_j = std::max(worst_j, std::abs(sj(k, c) - joints[(i * 24 + k) * 3 + c]));
    }
    EXPECT_LT(worst_v, 1e-5) << "max vertex difference (m)";
    EXPECT_LT(worst_j, 1e-5) << "max joint difference (m)";
}

TEST(DefaultModel, PartLabelsAreCompleteAndMirrorSymmetric) {
    const BodyModel& m = Model();
    ASSERT_EQ(static_cast<int>(m.part_labels.size()), m.num_vertices());
    std::array<int, kNumParts> count{};
    for (uint8_t p : m.part_labels) {
        ASSERT_LT(p, kNumParts);
        ++count[p];
    }
    for (int p = 0; p < kNumParts; ++p) EXPECT_GT(count[p], m.num_vertices() / 50) << kPartNames[p];
    auto close = [](int a, int b) { return std::abs(a - b) <= 0.05 * std::max(a, b); };
    EXPECT_TRUE(close(count[kLeftArm], count[kRightArm])) << count[kLeftArm] << " vs " << count[kRightArm];
    EXPECT_TRUE(close(count[kLeftLeg], count[kRightLeg])) << count[kLeftLeg] << " vs " << count[kRightLeg];
    // Left parts lie on +X, right parts on −X.
    for (int v = 0; v < m.num_vertices(); ++v) {
        if (m.part_labels[v] == kLeftArm || m.part_labels[v] == kLeftLeg) {
            ASSERT_GT(m.v_template(v, 0), -0.02) << v;
        }
        if (m.part_labels[v] == kRightArm || m.part_labels[v] == kRightLeg) {
            ASSERT_LT(m.v_template(v, 0), 0.02) << v;
        }
    }
    // Mirrored vertices (x → −x) carry the mirrored label for nearly every vertex.
    using K = CGAL::Simple_cartesian<double>;
    using Search = CGAL::Orthogonal_k_neighbor_search<CGAL::Search_traits_3<K>>;
    std::vector<K::Point_3> pts;
    for (int v = 0; v < m.num_vertices(); ++v)
        pts.emplace_back(m.v_template(v, 0), m.v_template(v, 1), m.v_template(v, 2));
    Search::Tree tree(pts.begin(), pts.end());
    auto index_of = [&](const K::Point_3& p) {
        return static_cast<int>(std::find(pts.begin(), pts.end(), p) - pts.begin());
    };
    const uint8_t mirror[kNumParts] = {kHead, kRightArm, kLeftArm, kTorso, kRightLeg, kLeftLeg};
    int agree = 0, total = 0;
    for (int v = 0; v < m.num_vertices(); v += 7) {
        Search s(tree, K::Point_3(-m.v_template(v, 0), m.v_template(v, 1), m.v_template(v, 2)), 1);
        int u = index_of(s.begin()->first);
        agree += m.part_labels[u] == mirror[m.part_labels[v]];
        ++total;
    }
    EXPECT_GT(agree, 0.97 * total) << agree << " of " << total;
    // Sub-labels: both hands, both feet and a face exist.
    std::array<int, kNumSubLabels> sub{};
    for (uint8_t s : m.sub_labels) ++sub[s];
    for (int s = 1; s < kNumSubLabels; ++s) EXPECT_GT(sub[s], 50) << kSubLabelNames[s];
    EXPECT_TRUE(close(sub[kLeftHand], sub[kRightHand]));
    EXPECT_TRUE(close(sub[kLeftFoot], sub[kRightFoot]));
}

}  // namespace
}  // namespace gh::body
