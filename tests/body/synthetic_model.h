// A tiny SMPL-layout model built in code: vertex j (< 24) sits on joint j and is skinned only to it, the
// joint regressor picks exactly that vertex, so every posed joint and vertex has a closed form.
#pragma once

#include "body/body_model.h"
#include "io/npz.h"

namespace gh::body::testing {

inline BodyModel MakeSyntheticModel() {
    BodyModel m;
    m.source = "synthetic";
    // Rough T-pose joint layout (metres, Y up, left = +X).
    const double j[kNumSmplJoints][3] = {{0, 0.9, 0},    {0.1, 0.85, 0},  {-0.1, 0.85, 0},  {0, 1.0, 0},
                                         {0.1, 0.5, 0},  {-0.1, 0.5, 0},  {0, 1.15, 0},     {0.1, 0.1, 0},
                                         {-0.1, 0.1, 0}, {0, 1.3, 0},     {0.1, 0.02, 0.1}, {-0.1, 0.02, 0.1},
                                         {0, 1.5, 0},    {0.08, 1.42, 0}, {-0.08, 1.42, 0}, {0, 1.6, 0.02},
                                         {0.2, 1.42, 0}, {-0.2, 1.42, 0}, {0.45, 1.42, 0},  {-0.45, 1.42, 0},
                                         {0.7, 1.42, 0}, {-0.7, 1.42, 0}, {0.8, 1.42, 0},   {-0.8, 1.42, 0}};
    const int V = kNumSmplJoints + 2;
    m.v_template.resize(V, 3);
    for (int k = 0; k < kNumSmplJoints; ++k) m.v_template.row(k) << j[k][0], j[k][1], j[k][2];
    m.v_template.row(24) << 0.575, 1.45, 0.0;  // between left elbow and left wrist, skinned half and half
    m.v_template.row(25) << 0.0, 1.0, 0.1;     // belly, skinned to spine1
    m.faces.resize(4, 3);
    m.faces << 18, 20, 24, 0, 3, 25, 3, 6, 25, 12, 15, 9;
    m.weights = Eigen::MatrixXd::Zero(V, kNumSmplJoints);
    for (int k = 0; k < kNumSmplJoints; ++k) m.weights(k, k) = 1;
    m.weights(24, 18) = 0.5;
    m.weights(24, 20) = 0.5;
    m.weights(25, 3) = 1;
    m.j_regressor = Eigen::MatrixXd::Zero(kNumSmplJoints, V);
    for (int k = 0; k < kNumSmplJoints; ++k) m.j_regressor(k, k) = 1;
    // Two shape directions: β0 scales height (y), β1 widens (x).
    m.shapedirs = Eigen::MatrixXd::Zero(3 * V, 2);
    for (int v = 0; v < V; ++v) {
        m.shapedirs(3 * v + 1, 0) = 0.1 * m.v_template(v, 1);
        m.shapedirs(3 * v + 0, 1) = 0.1 * m.v_template(v, 0);
    }
    m.parents.assign(kSmplParents.begin(), kSmplParents.end());
    for (int v = 0; v < V; ++v) m.part_labels.push_back(kSmplJointPart[v < 24 ? v : (v == 24 ? 18 : 3)]);
    m.sub_labels.assign(V, kNoSub);
    for (int k = 0; k < kNumSmplJoints; ++k) m.smpl_joint[k] = k;
    return m;
}

// The same model as an official-layout .npz archive (kintree stored unsigned like SMPL's pickles).
inline io::Npz SyntheticModelNpz(const BodyModel& m) {
    const int64_t V = m.num_vertices(), J = m.num_joints(), B = m.num_betas();
    io::Npz npz;
    std::vector<double> vt(m.v_template.data(), m.v_template.data() + 3 * V);
    npz.Set("v_template", io::Array::From<double>({V, 3}, vt));
    std::vector<uint32_t> f(m.faces.data(), m.faces.data() + m.faces.size());
    npz.Set("f", io::Array::From<uint32_t>({m.num_faces(), 3}, f));
    std::vector<double> sd(3 * V * B);
    for (int64_t r = 0; r < 3 * V; ++r)
        for (int64_t b = 0; b < B; ++b) sd[r * B + b] = m.shapedirs(r, b);
    npz.Set("shapedirs", io::Array::From<double>({V, 3, B}, sd));
    npz.Set("posedirs",
            io::Array::From<double>({V, 3, 9 * (J - 1)}, std::vector<double>(3 * V * 9 * (J - 1), 0.0)));
    std::vector<double> jr(J * V), w(V * J);
    for (int64_t a = 0; a < J; ++a)
        for (int64_t v = 0; v < V; ++v) jr[a * V + v] = m.j_regressor(a, v), w[v * J + a] = m.weights(v, a);
    npz.Set("J_regressor", io::Array::From<double>({J, V}, jr));
    npz.Set("weights", io::Array::From<double>({V, J}, w));
    std::vector<uint32_t> kt(2 * J);
    for (int64_t k = 0; k < J; ++k) {
        kt[k] = m.parents[k] < 0 ? 4294967295u : static_cast<uint32_t>(m.parents[k]);
        kt[J + k] = static_cast<uint32_t>(k);
    }
    npz.Set("kintree_table", io::Array::From<uint32_t>({2, J}, kt));
    return npz;
}

}  // namespace gh::body::testing
