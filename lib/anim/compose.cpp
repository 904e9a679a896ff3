#include "anim/compose.h"

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>
#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>

#include "anim/kd_tree.h"
#include "anim/sh_rotation.h"
#include "anim/skinning.h"
#include "body/body_gaussians.h"
#include "io/error.h"
#include "splat/rasterize.h"

namespace gh::anim {
namespace {

using Kernel = CGAL::Simple_cartesian<double>;
using Point = Kernel::Point_3;
using Triangle = Kernel::Triangle_3;
using TriIterator = std::vector<Triangle>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<Kernel, TriIterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, Primitive>>;

Eigen::Vector3d Vertex(const std::vector<double>& v, int32_t i) {
    return {v[3 * i], v[3 * i + 1], v[3 * i + 2]};
}

std::string Normalise(const std::string& name) {
    std::string s;
    for (char c : name)
        s += c == ' ' || c == '-' ? '_' : static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

Eigen::Matrix3d EulerDeg(const Eigen::Vector3d& e) {
    const double k = M_PI / 180;
    return (Eigen::AngleAxisd(k * e.z(), Eigen::Vector3d::UnitZ()) *
            Eigen::AngleAxisd(k * e.y(), Eigen::Vector3d::UnitY()) *
            Eigen::AngleAxisd(k * e.x(), Eigen::Vector3d::UnitX()))
        .toRotationMatrix();
}

// The SO(3) projection of a sum of rotations (the chordal L2 mean).
Eigen::Matrix3d ProjectToRotation(const Eigen::Matrix3d& m) {
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
    d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
    return svd.matrixU() * d * svd.matrixV().transpose();
}

double Scalar(double x) { return x; }
template <class J>
double Scalar(const J& j) {
    return j.a;
}

// The object point under the corrected transform: X = R̄·(R(δa)·(x − m) + m + δT) + t̄.
struct Corrected {
    Eigen::Vector3d x, m;
    Eigen::Matrix3d rbar;
    Eigen::Vector3d tbar;
    template <class T>
    void operator()(const T* d, T* out) const {
        const T p[3] = {T(x[0] - m[0]), T(x[1] - m[1]), T(x[2] - m[2])};
        T q[3];
        ceres::AngleAxisRotatePoint(d, p, q);
        T v[3];
        for (int c = 0; c < 3; ++c) v[c] = q[c] + T(m[c]) + d[3 + c];
        for (int r = 0; r < 3; ++r)
            out[r] = T(rbar(r, 0)) * v[0] + T(rbar(r, 1)) * v[1] + T(rbar(r, 2)) * v[2] + T(tbar[r]);
    }
};

// Correspondence consistency (AvatarGO's L_CA): the object point stays where its nearest vertex carries it.
struct CorrespondenceCost {
    Corrected map;
    Eigen::Vector3d target;
    double w;
    template <class T>
    bool operator()(const T* d, T* r) const {
        T X[3];
        map(d, X);
        for (int c = 0; c < 3; ++c) r[c] = T(w) * (X[c] - T(target[c]));
        return true;
    }
};

// Non-penetration: w·max(0, margin − φ(X)), φ linearised at the current point (its value and gradient are
// exact there, which is all a Gauss–Newton step uses).
struct PenetrationCost {
    Corrected map;
    const BodySdf* sdf;
    double margin, w;
    template <class T>
    bool operator()(const T* d, T* r) const {
        T X[3];
        map(d, X);
        const Eigen::Vector3d x0(Scalar(X[0]), Scalar(X[1]), Scalar(X[2]));
        Eigen::Vector3d g;
        const double phi = sdf->Distance(x0, &g);
        if (phi >= margin) {
            r[0] = T(0) * X[0];
            return true;
        }
        T lin = T(phi);
        for (int c = 0; c < 3; ++c) lin += T(g[c]) * (X[c] - T(x0[c]));
        r[0] = T(w) * (T(margin) - lin);
        return true;
    }
};

struct SmoothCost {
    double prev[6];
    double w;
    template <class T>
    bool operator()(const T* d, T* r) const {
        for (int k = 0; k < 6; ++k) r[k] = T(w) * (d[k] - T(prev[k]));
        return true;
    }
};

}  // namespace

bool ContactRegion(const body::BodyModel& m, const std::string& name, std::vector<uint8_t>* mask) {
    const std::string n = Normalise(name);
    const int V = m.num_vertices();
    mask->assign(V, 0);
    auto sub = [&](std::initializer_list<int> codes) {
        for (int v = 0; v < V; ++v)
            for (int c : codes)
                if (m.sub_labels[v] == c) (*mask)[v] = 1;
    };
    if (n == "left_hand") {
        sub({body::kLeftHand});
    } else if (n == "right_hand" || n == "hand") {
        sub({body::kRightHand});
    } else if (n == "both_hands" || n == "hands") {
        sub({body::kLeftHand, body::kRightHand});
    } else if (n == "left_foot") {
        sub({body::kLeftFoot});
    } else if (n == "right_foot" || n == "foot") {
        sub({body::kRightFoot});
    } else if (n == "face") {
        sub({body::kFace});
    } else {
        int part = -1;
        for (int p = 0; p < body::kNumParts; ++p)
            if (n == body::kPartNames[p]) part = p;
        if (part < 0) return false;
        for (int v = 0; v < V; ++v) (*mask)[v] = m.part_labels[v] == part;
    }
    return std::any_of(mask->begin(), mask->end(), [](uint8_t x) { return x != 0; });
}

std::vector<double> MaskWeights(const io::GaussianCloud& cloud, const splat::Camera& camera,
                                const std::vector<float>& mask) {
    const int64_t n = cloud.size();
    const std::vector<float> grey(3 * static_cast<size_t>(n), 0.f);  // SH DC 0: colour 0.5
    splat::GaussianView view = splat::ViewOf(cloud);
    view.sh_degree = 0;
    view.sh = grey.data();
    splat::RenderOptions ropt;
    ropt.depth_outputs = false;
    splat::RenderState state;
    splat::Render(view, camera, ropt, &state);
    splat::RenderGradients g;
    g.rgb.assign(3 * mask.size(), 0.f);
    for (size_t u = 0; u < mask.size(); ++u) g.rgb[3 * u] = mask[u];
    splat::GaussianGradients grads;
    splat::RenderBackward(view, camera, ropt, state, g, &grads);
    std::vector<double> w(n);
    for (int64_t i = 0; i < n; ++i) w[i] = grads.sh[3 * i] / io::kShC0;  // dC/d(DC) = C0·α·T
    return w;
}

struct BodySdf::Impl {
    std::vector<Triangle> tris;
    std::vector<Eigen::Vector3d> normals;
    Tree tree;
};

BodySdf::BodySdf() : impl_(std::make_unique<Impl>()) {}
BodySdf::~BodySdf() = default;

void BodySdf::Build(const std::vector<double>& v, const body::RowMatrixX3i& faces) {
    Impl& s = *impl_;
    s.tris.clear();
    s.normals.clear();
    for (Eigen::Index f = 0; f < faces.rows(); ++f) {
        const Eigen::Vector3d a = Vertex(v, faces(f, 0)), b = Vertex(v, faces(f, 1)),
                              c = Vertex(v, faces(f, 2));
        s.tris.emplace_back(Point(a.x(), a.y(), a.z()), Point(b.x(), b.y(), b.z()),
                            Point(c.x(), c.y(), c.z()));
        s.normals.push_back(body::FaceUnitNormal(a, b, c));
    }
    s.tree.rebuild(s.tris.begin(), s.tris.end());
    s.tree.accelerate_distance_queries();
}

double BodySdf::Distance(const Eigen::Vector3d& p, Eigen::Vector3d* gradient) const {
    const Impl& s = *impl_;
    const auto hit = s.tree.closest_point_and_primitive(Point(p.x(), p.y(), p.z()));
    const Eigen::Vector3d q(hit.first.x(), hit.first.y(), hit.first.z());
    const Eigen::Vector3d& n = s.normals[hit.second - s.tris.begin()];
    const Eigen::Vector3d d = p - q;
    const double len = d.norm();
    const double sign = d.dot(n) < 0 ? -1.0 : 1.0;
    if (gradient) *gradient = len > 1e-9 ? Eigen::Vector3d(sign * d / len) : n;
    return sign * len;
}

HeldObject::HeldObject(const io::GaussianCloud& object, const std::string& object_source, const BodyRig& rig,
                       const RigFrame& source, const Eigen::Vector3d& center,
                       const std::vector<float>& human_means, const std::vector<int32_t>& human_anchor,
                       const std::vector<uint8_t>& contact_mask, const ComposeOptions& o,
                       const std::vector<double>& human_weights)
    : rig_(&rig), center_(center), placed_(object), options_(o), contact_mask_(contact_mask) {
    if (object.size() == 0) throw InputError(object_source, "element 'vertex'", "has no Gaussians");
    // Eq. 12: T = centroid of the human Gaussians on the contact region (PLY frame).
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
    double on = 0;
    for (size_t i = 0; i < human_anchor.size(); ++i) {
        const double w =
            human_weights.empty() ? (contact_mask[human_anchor[i]] ? 1.0 : 0.0) : human_weights[i];
        if (w <= 0) continue;
        t += w * Eigen::Vector3d(human_means[3 * i], human_means[3 * i + 1], human_means[3 * i + 2]);
        on += w;
    }
    if (!(on > 0)) throw Error("no Gaussian of the human lies on the contact region '" + o.contact + "'");
    t /= on;
    // The contact region's rotation from the rest pose to the source pose: R and the offset are given in its
    // rest frame (header).
    Eigen::Matrix3d frame = Eigen::Matrix3d::Identity();
    if (!o.world_frame) {
        Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
        for (int v = 0; v < rig.num_vertices(); ++v)
            if (contact_mask[v]) sum += PolarRotation(source.vertex[v].leftCols<3>());
        if (sum.squaredNorm() > 0) frame = PolarRotation(sum);
    }
    t += frame * o.offset;
    // S: the object's largest extent set to --object-size, or to a multiple of the contact region's.
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
    for (int64_t i = 0; i < object.size(); ++i) {
        const Eigen::Vector3d p(object.means[3 * i], object.means[3 * i + 1], object.means[3 * i + 2]);
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
    }
    const Eigen::Vector3d c_obj = 0.5 * (lo + hi);
    const double extent = std::max((hi - lo).maxCoeff(), 1e-9);
    Eigen::Vector3d clo = Eigen::Vector3d::Constant(INFINITY), chi = -clo;
    for (int v = 0; v < rig.num_vertices(); ++v) {
        if (!contact_mask[v]) continue;
        clo = clo.cwiseMin(Vertex(source.vertices, v));
        chi = chi.cwiseMax(Vertex(source.vertices, v));
    }
    const double scale = o.size > 0 ? o.size / extent : o.size_to_contact * (chi - clo).maxCoeff() / extent;
    const Eigen::Matrix3d r = frame * EulerDeg(o.rotation_deg);
    const Eigen::Quaternionf qr(r.cast<float>());
    ShRotation shr;
    MakeShRotation(r, object.sh_degree, &shr);
    const int K = object.num_sh();
    std::vector<float> sh(K * 3);
    for (int64_t i = 0; i < object.size(); ++i) {
        const Eigen::Vector3d p(object.means[3 * i], object.means[3 * i + 1], object.means[3 * i + 2]);
        const Eigen::Vector3d x = t + scale * r * (p - c_obj);
        for (int c = 0; c < 3; ++c) {
            placed_.means[3 * i + c] = static_cast<float>(x[c]);
            placed_.log_scales[3 * i + c] += static_cast<float>(std::log(scale));
        }
        Eigen::Quaternionf q(object.quats[4 * i], object.quats[4 * i + 1], object.quats[4 * i + 2],
                             object.quats[4 * i + 3]);
        q = (qr * q.normalized()).normalized();
        placed_.quats[4 * i] = q.w();
        placed_.quats[4 * i + 1] = q.x();
        placed_.quats[4 * i + 2] = q.y();
        placed_.quats[4 * i + 3] = q.z();
        if (object.sh_degree > 0) {
            ApplyShRotation(shr, object.sh_degree, &object.sh[i * K * 3], sh.data());
            std::copy(sh.begin(), sh.end(), placed_.sh.begin() + i * K * 3);
        }
    }
    placed_.binding = {};

    // Eq. 14's correspondences: each object Gaussian's nearest canonical (source-posed) body vertex.
    const int V = rig.num_vertices();
    std::vector<Eigen::Vector3d> pts(V);
    for (int v = 0; v < V; ++v) pts[v] = Vertex(source.vertices, v);
    const PointKdTree tree(pts);
    std::vector<int32_t> slot_of(V, -1);
    const int64_t M = placed_.size();
    std::vector<int32_t> slot(M);
    for (int64_t i = 0; i < M; ++i) {
        const Eigen::Vector3d x =
            Eigen::Vector3d(placed_.means[3 * i], placed_.means[3 * i + 1], placed_.means[3 * i + 2]) +
            center;
        const int32_t v = tree.Nearest(x);
        if (slot_of[v] < 0) {
            slot_of[v] = static_cast<int32_t>(vertices_.size());
            vertices_.push_back(v);
            vertex_count_.push_back(0);
            vertex_sum_.push_back(Eigen::Vector3d::Zero());
        }
        slot[i] = slot_of[v];
        vertex_count_[slot[i]] += 1;
        vertex_sum_[slot[i]] += x;
        object_mean_ += x;
    }
    object_mean_ /= static_cast<double>(M);
    vertex_src_inv_.resize(vertices_.size());
    for (size_t s = 0; s < vertices_.size(); ++s) {
        const Affine34& a = source.vertex[vertices_[s]];
        const Eigen::Matrix3d inv = a.leftCols<3>().inverse();
        vertex_src_inv_[s].leftCols<3>() = inv;
        vertex_src_inv_[s].col(3) = -inv * a.col(3);
    }
    const int64_t n_sample = std::min<int64_t>(std::max(1, o.samples), M);
    for (int64_t k = 0; k < n_sample; ++k) {
        const int64_t i = k * M / n_sample;
        sample_.push_back(
            Eigen::Vector3d(placed_.means[3 * i], placed_.means[3 * i + 1], placed_.means[3 * i + 2]) +
            center);
        sample_slot_.push_back(slot[i]);
    }
    const int64_t n_measure = std::min<int64_t>(4096, M);
    for (int64_t k = 0; k < n_measure; ++k) {
        const int64_t i = k * M / n_measure;
        measure_points_.push_back(
            Eigen::Vector3d(placed_.means[3 * i], placed_.means[3 * i + 1], placed_.means[3 * i + 2]) +
            center);
    }
}

HeldObject::~HeldObject() = default;

PenetrationStats HeldObject::Measure(const RigidTransform& t, const BodySdf& sdf,
                                     const std::vector<Eigen::Vector3d>& contact_points) const {
    PenetrationStats s;
    const PointKdTree contact(contact_points);
    int64_t inside = 0;
    double closest = INFINITY;
    for (const Eigen::Vector3d& x : measure_points_) {
        const Eigen::Vector3d p = t.rotation * x + t.translation;
        const double phi = sdf.Distance(p);
        if (phi < 0) {
            ++inside;
            s.max_depth = std::max(s.max_depth, -phi);
        }
        double d2;
        contact.Nearest(p, &d2);
        closest = std::min(closest, d2);
    }
    s.inside_fraction = static_cast<double>(inside) / static_cast<double>(measure_points_.size());
    s.contact_distance = std::sqrt(closest);
    return s;
}

HeldObject::FrameResult HeldObject::Step(const RigFrame& frame) {
    FrameResult out;
    // Eq. 14: per-vertex transforms M_s = A_v(t)·A_v(source)⁻¹, their chordal mean rotation and the
    // translation that carries the object's mean point to the mean of its carried points.
    Eigen::Matrix3d rsum = Eigen::Matrix3d::Zero();
    Eigen::Vector3d target_sum = Eigen::Vector3d::Zero();
    double total = 0;
    std::vector<Affine34> m(vertices_.size());
    for (size_t s = 0; s < vertices_.size(); ++s) {
        const Affine34& a = frame.vertex[vertices_[s]];
        m[s].leftCols<3>() = a.leftCols<3>() * vertex_src_inv_[s].leftCols<3>();
        m[s].col(3) = a.leftCols<3>() * vertex_src_inv_[s].col(3) + a.col(3);
        rsum += vertex_count_[s] * PolarRotation(m[s].leftCols<3>());
        target_sum += m[s].leftCols<3>() * vertex_sum_[s] + vertex_count_[s] * m[s].col(3);
        total += vertex_count_[s];
    }
    out.plain.rotation = ProjectToRotation(rsum);
    out.plain.translation = target_sum / total - out.plain.rotation * object_mean_;

    BodySdf sdf;
    sdf.Build(frame.vertices, rig_->model().faces);
    std::vector<Eigen::Vector3d> contact_points;
    for (int v = 0; v < rig_->num_vertices(); ++v)
        if (contact_mask_[v]) contact_points.push_back(Vertex(frame.vertices, v));
    out.plain_stats = Measure(out.plain, sdf, contact_points);

    out.optimised = out.plain;
    if (options_.optimise) {
        double delta[6];
        std::copy(delta_prev_, delta_prev_ + 6, delta);
        ceres::Problem problem;
        const double n = static_cast<double>(sample_.size());
        const double w_ca = options_.w_ca / std::sqrt(n), w_pen = options_.w_pen / std::sqrt(n);
        for (size_t k = 0; k < sample_.size(); ++k) {
            const Corrected map{sample_[k], object_mean_, out.plain.rotation, out.plain.translation};
            const Affine34& ms = m[sample_slot_[k]];
            const Eigen::Vector3d target = ms.leftCols<3>() * sample_[k] + ms.col(3);
            problem.AddResidualBlock(new ceres::AutoDiffCostFunction<CorrespondenceCost, 3, 6>(
                                         new CorrespondenceCost{map, target, w_ca}),
                                     nullptr, delta);
            problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PenetrationCost, 1, 6>(
                                         new PenetrationCost{map, &sdf, options_.margin, w_pen}),
                                     nullptr, delta);
        }
        if (frames_ > 0) {
            SmoothCost* smooth = new SmoothCost{};
            std::copy(delta_prev_, delta_prev_ + 6, smooth->prev);
            smooth->w = options_.w_smooth;
            problem.AddResidualBlock(new ceres::AutoDiffCostFunction<SmoothCost, 6, 6>(smooth), nullptr,
                                     delta);
        }
        ceres::Solver::Options so;
        so.linear_solver_type = ceres::DENSE_QR;
        so.max_num_iterations = options_.iterations;
        so.logging_type = ceres::SILENT;
        so.minimizer_progress_to_stdout = false;
        so.num_threads = 1;
        ceres::Solver::Summary summary;
        ceres::Solve(so, &problem, &summary);
        double rot[9];
        ceres::AngleAxisToRotationMatrix(delta, ceres::ColumnMajorAdapter3x3(rot));
        const Eigen::Matrix3d rd = Eigen::Map<const Eigen::Matrix3d>(rot);
        out.optimised.rotation = out.plain.rotation * rd;
        out.optimised.translation = out.plain.rotation * (object_mean_ - rd * object_mean_ +
                                                          Eigen::Vector3d(delta[3], delta[4], delta[5])) +
                                    out.plain.translation;
        std::copy(delta, delta + 6, delta_prev_);
        out.optimised_stats = Measure(out.optimised, sdf, contact_points);
    } else {
        out.optimised_stats = out.plain_stats;
    }
    ++frames_;
    return out;
}

void HeldObject::Apply(const RigidTransform& t, float* means, float* quats, float* sh_out) const {
    const Eigen::Matrix3f r = t.rotation.cast<float>();
    const Eigen::Vector3f shift = (t.rotation * center_ + t.translation - center_).cast<float>();
    const Eigen::Quaternionf qr(r);
    const int K = placed_.num_sh();
    ShRotation shr;
    if (sh_out && placed_.sh_degree > 0) MakeShRotation(t.rotation, placed_.sh_degree, &shr);
    for (int64_t i = 0; i < placed_.size(); ++i) {
        const Eigen::Vector3f p =
            r * Eigen::Vector3f(placed_.means[3 * i], placed_.means[3 * i + 1], placed_.means[3 * i + 2]) +
            shift;
        for (int c = 0; c < 3; ++c) means[3 * i + c] = p[c];
        const Eigen::Quaternionf q =
            qr * Eigen::Quaternionf(placed_.quats[4 * i], placed_.quats[4 * i + 1], placed_.quats[4 * i + 2],
                                    placed_.quats[4 * i + 3]);
        quats[4 * i] = q.w();
        quats[4 * i + 1] = q.x();
        quats[4 * i + 2] = q.y();
        quats[4 * i + 3] = q.z();
        if (sh_out) {
            if (placed_.sh_degree > 0)
                ApplyShRotation(shr, placed_.sh_degree, &placed_.sh[i * K * 3], sh_out + i * K * 3);
            else
                std::copy(&placed_.sh[i * K * 3], &placed_.sh[i * K * 3] + K * 3, sh_out + i * K * 3);
        }
    }
}

}  // namespace gh::anim
