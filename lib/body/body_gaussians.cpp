#include "body/body_gaussians.h"

#include <CGAL/Orthogonal_k_neighbor_search.h>
#include <CGAL/Search_traits_3.h>
#include <CGAL/Simple_cartesian.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>

#include "io/error.h"

namespace gh::body {
namespace {

using Kernel = CGAL::Simple_cartesian<double>;
using Point = Kernel::Point_3;
using Traits = CGAL::Search_traits_3<Kernel>;
using KnnSearch = CGAL::Orthogonal_k_neighbor_search<Traits>;
using KdTree = KnnSearch::Tree;

// Uniform double in [0, 1) from the top 53 bits: the same stream on every standard library.
double Uniform(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0); }

// Rotation whose third column is the unit normal n and first column lies along `tangent` (projected).
Eigen::Quaterniond FrameFromNormal(const Eigen::Vector3d& n, const Eigen::Vector3d& tangent) {
    Eigen::Vector3d t = tangent - tangent.dot(n) * n;
    if (t.squaredNorm() < 1e-20) t = n.unitOrthogonal();
    t.normalize();
    Eigen::Matrix3d r;
    r.col(0) = t;
    r.col(1) = n.cross(t);
    r.col(2) = n;
    Eigen::Quaterniond q(r);
    q.normalize();
    if (q.w() < 0) q.coeffs() *= -1;  // a canonical sign keeps files diff-friendly
    return q;
}

double Logit(double p) { return std::log(p / (1.0 - p)); }

}  // namespace

Eigen::Vector3d PartColor(int part) {
    static const Eigen::Vector3d kColors[kNumParts] = {
        {0.95, 0.78, 0.22},  // head: yellow
        {0.20, 0.55, 0.95},  // left arm: blue
        {0.95, 0.30, 0.25},  // right arm: red
        {0.60, 0.60, 0.65},  // torso: grey
        {0.20, 0.80, 0.55},  // left leg: green
        {0.85, 0.40, 0.85},  // right leg: magenta
    };
    return kColors[std::clamp(part, 0, kNumParts - 1)];
}

std::vector<double> NearestNeighbourSpacing(const RowMatrixX3d& points, int k) {
    const int64_t n = points.rows();
    std::vector<double> spacing(n, 0.0);
    if (n < 2) {
        std::fill(spacing.begin(), spacing.end(), 0.01);
        return spacing;
    }
    k = static_cast<int>(std::min<int64_t>(k, n - 1));
    std::vector<Point> pts;
    pts.reserve(n);
    for (int64_t i = 0; i < n; ++i) pts.emplace_back(points(i, 0), points(i, 1), points(i, 2));
    KdTree tree(pts.begin(), pts.end());
    tree.build();  // build once up front: queries from several threads must not trigger a lazy build
    tbb::parallel_for(tbb::blocked_range<int64_t>(0, n, 1024), [&](const tbb::blocked_range<int64_t>& r) {
        for (int64_t i = r.begin(); i != r.end(); ++i) {
            // k + 1: the query point finds itself first (distance 0).
            KnnSearch search(tree, pts[i], static_cast<unsigned>(k + 1));
            double sum = 0;
            int used = 0;
            bool self_skipped = false;
            for (const auto& [p, d2] : search) {
                if (!self_skipped && d2 == 0.0) {
                    self_skipped = true;
                    continue;
                }
                if (used == k) break;
                sum += d2;
                ++used;
            }
            spacing[i] = used > 0 ? std::sqrt(sum / used) : 0.0;
        }
    });
    double smallest = 0;
    for (double s : spacing) {
        if (s > 0 && (smallest == 0 || s < smallest)) smallest = s;
    }
    if (smallest == 0) smallest = 1e-3;
    for (double& s : spacing) {
        if (s <= 0) s = smallest;
    }
    return spacing;
}

SurfaceSamples SampleSurface(const RowMatrixX3d& vertices, const RowMatrixX3i& faces, int64_t count,
                             std::mt19937_64& rng, const std::string& source, const std::string& field) {
    const int64_t F = faces.rows();
    if (F == 0) throw InputError(source, field, "has no faces to sample");
    // Area-weighted face choice by inverse CDF, uniform barycentrics by the square-root warp.
    std::vector<double> cdf(F);
    double total = 0;
    for (int64_t f = 0; f < F; ++f) {
        Eigen::Vector3d a = vertices.row(faces(f, 0)), b = vertices.row(faces(f, 1)),
                        c = vertices.row(faces(f, 2));
        total += 0.5 * (b - a).cross(c - a).norm();
        cdf[f] = total;
    }
    if (!(total > 0)) throw InputError(source, field, "the mesh has zero area");
    const int64_t n = std::max<int64_t>(count, 0);
    SurfaceSamples s;
    s.face.resize(n);
    s.weights.resize(n);
    s.points.resize(n, 3);
    s.normals.resize(n);
    s.tangents.resize(n);
    for (int64_t i = 0; i < n; ++i) {
        double u = Uniform(rng) * total;
        int64_t f = std::min<int64_t>(std::upper_bound(cdf.begin(), cdf.end(), u) - cdf.begin(), F - 1);
        double r1 = std::sqrt(Uniform(rng)), r2 = Uniform(rng);
        double w0 = 1.0 - r1, w1 = r1 * (1.0 - r2), w2 = r1 * r2;
        Eigen::Vector3d a = vertices.row(faces(f, 0)), b = vertices.row(faces(f, 1)),
                        c = vertices.row(faces(f, 2));
        s.face[i] = static_cast<int32_t>(f);
        s.weights[i] = {w0, w1, w2};
        s.points.row(i) = (w0 * a + w1 * b + w2 * c).transpose();
        Eigen::Vector3d fn = (b - a).cross(c - a);
        s.normals[i] = fn.squaredNorm() > 0 ? fn.normalized() : Eigen::Vector3d::UnitY();
        s.tangents[i] = b - a;
    }
    return s;
}

io::GaussianCloud SurfaceGaussians(const RowMatrixX3d& centers, const std::vector<Eigen::Vector3d>& normals,
                                   const std::vector<Eigen::Vector3d>& tangents,
                                   const std::vector<Eigen::Vector3d>& rgb, int sh_degree, double opacity,
                                   double flatness, int knn) {
    if (sh_degree < 0 || sh_degree > 3) throw Error("sh degree must be 0..3");
    if (!(opacity > 0 && opacity < 1)) throw Error("opacity must lie in (0, 1)");
    if (!(flatness > 0 && flatness <= 1)) throw Error("flatness must lie in (0, 1]");
    const int64_t n = centers.rows();
    std::vector<double> spacing = NearestNeighbourSpacing(centers, knn);

    io::GaussianCloud cloud;
    cloud.Resize(n, sh_degree);
    const int K = cloud.num_sh();
    const float opacity_logit = static_cast<float>(Logit(opacity));
    for (int64_t i = 0; i < n; ++i) {
        for (int c = 0; c < 3; ++c) cloud.means[3 * i + c] = static_cast<float>(centers(i, c));
        for (int c = 0; c < 3; ++c)
            cloud.sh[(i * K) * 3 + c] = static_cast<float>((rgb[i][c] - 0.5) / io::kShC0);
        cloud.opacities[i] = opacity_logit;
        const double s = std::log(spacing[i]);
        cloud.log_scales[3 * i + 0] = static_cast<float>(s);
        cloud.log_scales[3 * i + 1] = static_cast<float>(s);
        cloud.log_scales[3 * i + 2] = static_cast<float>(s + std::log(flatness));
        Eigen::Quaterniond q = FrameFromNormal(normals[i], tangents[i]);
        cloud.quats[4 * i + 0] = static_cast<float>(q.w());
        cloud.quats[4 * i + 1] = static_cast<float>(q.x());
        cloud.quats[4 * i + 2] = static_cast<float>(q.y());
        cloud.quats[4 * i + 3] = static_cast<float>(q.z());
    }
    return cloud;
}

io::GaussianCloud BodyToGaussians(const BodyModel& model, const RowMatrixX3d& vertices,
                                  const BodyGaussianOptions& o) {
    if (o.sh_degree < 0 || o.sh_degree > 3) throw Error("sh degree must be 0..3");
    if (!(o.opacity > 0 && o.opacity < 1)) throw Error("opacity must lie in (0, 1)");
    if (!(o.flatness > 0 && o.flatness <= 1)) throw Error("flatness must lie in (0, 1]");
    const RowMatrixX3i& faces = model.faces;
    const int64_t V = vertices.rows();
    const int64_t F = faces.rows();
    std::mt19937_64 rng(o.seed);

    // Each Gaussian: a face, barycentrics (b0, b1; b2 = 1 − b0 − b1), its surface point and frame.
    std::vector<int32_t> face_of;
    std::vector<float> b0, b1;
    RowMatrixX3d centers;
    std::vector<Eigen::Vector3d> normals, tangents;
    std::vector<uint8_t> part;

    if (o.mode == GaussianMode::kVertex) {
        // One Gaussian per vertex, bound to a face that has it as a corner.
        face_of.assign(V, -1);
        b0.assign(V, 0.f);
        b1.assign(V, 0.f);
        for (int64_t f = 0; f < F; ++f) {
            for (int c = 0; c < 3; ++c) {
                int32_t v = faces(f, c);
                if (face_of[v] >= 0) continue;
                face_of[v] = static_cast<int32_t>(f);
                b0[v] = c == 0 ? 1.f : 0.f;
                b1[v] = c == 1 ? 1.f : 0.f;
            }
        }
        centers = vertices;
        RowMatrixX3d vn = VertexNormals(vertices, faces);
        normals.resize(V);
        tangents.resize(V);
        for (int64_t v = 0; v < V; ++v) {
            normals[v] = vn.row(v).transpose();
            tangents[v] = Eigen::Vector3d::UnitX();
        }
        part = model.part_labels;
    } else {
        if (o.count <= 0) throw Error("--count must be positive");
        SurfaceSamples s = SampleSurface(vertices, faces, o.count, rng, model.source, "key 'f'");
        const int64_t n = o.count;
        face_of = std::move(s.face);
        b0.resize(n);
        b1.resize(n);
        part.resize(n);
        for (int64_t i = 0; i < n; ++i) {
            const Eigen::Vector3d& w = s.weights[i];
            b0[i] = static_cast<float>(w[0]);
            b1[i] = static_cast<float>(w[1]);
            int corner = w[0] >= w[1] && w[0] >= w[2] ? 0 : (w[1] >= w[2] ? 1 : 2);
            part[i] = model.part_labels[faces(face_of[i], corner)];
        }
        centers = std::move(s.points);
        normals = std::move(s.normals);
        tangents = std::move(s.tangents);
    }

    const int64_t n = centers.rows();
    std::vector<Eigen::Vector3d> rgb(n, Eigen::Vector3d::Constant(0.5));  // every ColorScheme sets it below
    for (int64_t i = 0; i < n; ++i) {
        switch (o.color) {
            case ColorScheme::kRandom:
                rgb[i] = {Uniform(rng), Uniform(rng), Uniform(rng)};
                break;
            case ColorScheme::kGray:
                rgb[i] = {0.5, 0.5, 0.5};
                break;
            case ColorScheme::kSkin:
                rgb[i] = {0.87, 0.68, 0.56};
                break;
            case ColorScheme::kParts:
                rgb[i] = PartColor(part[i]);
                break;
        }
    }
    io::GaussianCloud cloud =
        SurfaceGaussians(centers, normals, tangents, rgb, o.sh_degree, o.opacity, o.flatness, o.knn);
    cloud.binding.part = std::move(part);
    cloud.binding.face = std::move(face_of);
    cloud.binding.b0 = std::move(b0);
    cloud.binding.b1 = std::move(b1);
    cloud.binding.offset.assign(n, 0.f);
    return cloud;
}

}  // namespace gh::body
