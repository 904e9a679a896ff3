#include "eval/fid.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/partitioner.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "eval/fid_kernels.h"
#include "io/error.h"

namespace gh::eval {
namespace {

// Work is split into a fixed number of pieces that does not depend on the thread count, so the sums (and the
// FID's last bits) are the same on any machine.
constexpr int64_t kRowsPerBlock = 512;
constexpr int64_t kMaxChunks = 8;
constexpr int64_t kColsPerTask = 128;
// Runs f(0) … f(count − 1) as separate tasks (no range batching: pieces are few and of fixed size, and the
// cores take them one at a time, which keeps unequal pieces balanced).
template <class F>
void ForEachPiece(int64_t count, const F& f) {
    tbb::parallel_for(
        tbb::blocked_range<int64_t>(0, count, 1),
        [&](const tbb::blocked_range<int64_t>& r) {
            for (int64_t i = r.begin(); i != r.end(); ++i) f(i);
        },
        tbb::simple_partitioner());
}

// Fixed pieces [Edge(q), Edge(q + 1)) of a range of n, the same for any thread count.
int64_t Edge(int64_t n, int64_t q, int64_t pieces) { return n * q / pieces; }

// The Gram update's panel depth (rows packed at a time; a kPanelRows × gram_tile_cols strip stays in L1) and
// the number of row pieces of about equal work the lower triangle is split into for the cores.
constexpr int64_t kPanelRows = 384;
constexpr int64_t kGramPieces = 16;
constexpr int64_t kPackPieces = 8;
// Blocked tridiagonalisation (SymmetricEigenvalues): from this size, with panels of this many reflectors and
// the symmetric products split into this many pieces.
constexpr int64_t kBlockedTridiagonalFromDim = 256;
constexpr int64_t kTridiagonalPanel = 32;
constexpr int64_t kSymvPieces = 8;
// Matrix-vector products of fewer entries than this run on one core (a parallel region costs more).
constexpr int64_t kParallelProductFrom = 64 * 1024;

// Strips [first, last) of a panel of kc rows of row-major X (d wide), centred by `mean` (may be null), in the
// Gram kernel's layout: strip s is kc × W contiguous, columns past d zero.
template <int W>
void PackStrips(const double* x, int64_t kc, int64_t d, const double* mean, int64_t first, int64_t last,
                double* packed) {
    for (int64_t s = first; s < last; ++s) {
        const int64_t c0 = s * W;
        double* out = packed + s * kc * W;
        if (c0 + W <= d) {
            double mu[W];
            for (int l = 0; l < W; ++l) mu[l] = mean ? mean[c0 + l] : 0.0;
            for (int64_t r = 0; r < kc; ++r, out += W) {
                const double* row = x + r * d + c0;
                for (int l = 0; l < W; ++l) out[l] = row[l] - mu[l];
            }
        } else {
            for (int64_t r = 0; r < kc; ++r, out += W) {
                const double* row = x + r * d;
                for (int l = 0; l < W; ++l) {
                    const int64_t c = c0 + l;
                    out[l] = c < d ? row[c] - (mean ? mean[c] : 0.0) : 0.0;
                }
            }
        }
    }
}

// The lower triangle of (X − 1 meanᵀ)ᵀ (X − 1 meanᵀ) for row-major X (n×d; mean may be null). Each panel of
// kPanelRows centred rows is packed once into the kernel's strips, then the lower triangle's row blocks take
// their rank-kc update in parallel; every entry sums its rows in one fixed order (panels in turn, rows in
// turn inside the register tile), so the bits do not depend on the thread count.
Eigen::MatrixXd GramLower(const double* x, int64_t n, int64_t d, const double* mean) {
    const kernels::Table& k = kernels::Best();
    const int64_t strip = k.gram_strip, tile = k.gram_tile_rows;
    const int64_t padded = (d + tile - 1) / tile * tile;
    // Row pieces of the lower triangle with about equal work (boundaries at d·√(p/P), on tile rows).
    std::vector<int64_t> edges{0};
    for (int64_t p = 1; p <= kGramPieces; ++p) {
        const double at = static_cast<double>(d) * std::sqrt(static_cast<double>(p) / kGramPieces);
        const int64_t e =
            p == kGramPieces ? d : std::min(d, (static_cast<int64_t>(at) + tile / 2) / tile * tile);
        if (e > edges.back()) edges.push_back(e);
    }
    const int64_t pieces = static_cast<int64_t>(edges.size()) - 1;
    std::unique_ptr<double, decltype(&std::free)> packed(
        static_cast<double*>(
            std::aligned_alloc(64, static_cast<size_t>(padded * kPanelRows) * sizeof(double))),
        &std::free);
    if (!packed) throw Error("FID: out of memory for a " + std::to_string(d) + "-wide panel");
    Eigen::MatrixXd acc = Eigen::MatrixXd::Zero(d, d);
    for (int64_t r0 = 0; r0 < n; r0 += kPanelRows) {
        const int64_t kc = std::min(kPanelRows, n - r0);
        double* p = packed.get();
        ForEachPiece(kPackPieces, [&](int64_t piece) {
            const int64_t first = Edge(padded / strip, piece, kPackPieces);
            const int64_t last = Edge(padded / strip, piece + 1, kPackPieces);
            switch (strip) {
                case 8:
                    PackStrips<8>(x + r0 * d, kc, d, mean, first, last, p);
                    break;
                case 4:
                    PackStrips<4>(x + r0 * d, kc, d, mean, first, last, p);
                    break;
                default:
                    PackStrips<2>(x + r0 * d, kc, d, mean, first, last, p);
                    break;
            }
        });
        ForEachPiece(pieces, [&](int64_t b) {
            k.gram_panel(p, kc, d, edges[static_cast<size_t>(b)], edges[static_cast<size_t>(b) + 1],
                         acc.data());
        });
    }
    return acc;
}

// Aᵀ·B for d×d A, B, in fixed column blocks in parallel (Eigen's GEMM is single-threaded without OpenMP);
// `lower` when A is lower triangular (Aᵀ upper: a third of the work is skipped).
Eigen::MatrixXd ProductTn(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, bool lower = false) {
    const int64_t d = a.cols();
    Eigen::MatrixXd out(d, d);
    const int64_t tasks = (d + kColsPerTask - 1) / kColsPerTask;
    const kernels::Table& k = kernels::Best();
    ForEachPiece(tasks, [&](int64_t t) {
        const int64_t c0 = t * kColsPerTask, nc = std::min(kColsPerTask, d - c0);
        k.product_tn(a.data(), b.data(), d, c0, nc, out.data(), lower);
    });
    return out;
}

}  // namespace

Moments ComputeMoments(const RowMatrixXd& x) {
    const int64_t n = x.rows(), d = x.cols();
    if (n < 2) throw Error("FID needs at least 2 samples per set, got " + std::to_string(n));
    Moments m;
    m.count = n;
    // Mean: fixed row chunks summed in parallel, then added in chunk order.
    {
        const int64_t chunks = std::min<int64_t>(kMaxChunks, (n + kRowsPerBlock - 1) / kRowsPerBlock);
        std::vector<Eigen::VectorXd> partial(static_cast<size_t>(chunks));
        ForEachPiece(chunks, [&](int64_t c) {
            const int64_t r0 = n * c / chunks, r1 = n * (c + 1) / chunks;
            Eigen::VectorXd& sum = partial[static_cast<size_t>(c)];
            sum = Eigen::VectorXd::Zero(d);
            double* out = sum.data();
            for (int64_t r = r0; r < r1; ++r) {  // rows in order, contiguous
                const double* row = x.data() + r * d;
                for (int64_t k = 0; k < d; ++k) out[k] += row[k];
            }
        });
        m.mean = partial[0];
        for (int64_t c = 1; c < chunks; ++c) m.mean += partial[static_cast<size_t>(c)];
        m.mean /= static_cast<double>(n);
    }

    // Two passes (mean, then centred products) so large offsets do not cancel catastrophically.
    const Eigen::MatrixXd acc = GramLower(x.data(), n, d, m.mean.data());
    m.cov = acc.selfadjointView<Eigen::Lower>();
    m.cov /= static_cast<double>(n - 1);
    return m;
}

namespace {

// Eigenvalues (ascending) of the symmetric d×d `a` (lower triangle read). From kBlockedTridiagonalFromDim
// dimensions a blocked Householder reduction to tridiagonal form (LAPACK dsytrd / dlatrd, lower): panels of
// kTridiagonalPanel reflectors accumulated as A − V Wᵀ − W Vᵀ, so each column costs one symmetric
// matrix-vector product (split over the cores in fixed column pieces of equal area, summed in piece order)
// and each panel one rank-2k update (fixed column blocks); Eigen's unblocked reduction reads and writes the
// whole trailing triangle per column on one core. Then the tridiagonal QR of Eigen, values only.
Eigen::VectorXd SymmetricEigenvalues(Eigen::MatrixXd a) {
    const kernels::Table& k = kernels::Best();
    const int64_t n = a.rows();
    Eigen::VectorXd values(n);
    if (n < kBlockedTridiagonalFromDim) {
        if (!k.symmetric_eigenvalues(a.data(), n, values.data()))
            throw Error("FID: eigenvalue solver failed");
        return values;
    }
    const int64_t nb = kTridiagonalPanel;
    Eigen::VectorXd diag(n), sub(n - 1), w(n);
    Eigen::MatrixXd v(n, nb), wm(n, nb), partial(n, kSymvPieces);
    for (int64_t k0 = 0; k0 < n - 1; k0 += nb) {
        const int64_t b = std::min(nb, n - 1 - k0);
        v.setZero();
        wm.setZero();
        for (int64_t jj = 0; jj < b; ++jj) {
            const int64_t j = k0 + jj, m = n - j - 1;
            // This panel's earlier reflectors, not yet applied to column j.
            if (jj > 0) {
                a.col(j).tail(m + 1) -= v.block(j, 0, m + 1, jj) * wm.row(j).head(jj).transpose() +
                                        wm.block(j, 0, m + 1, jj) * v.row(j).head(jj).transpose();
            }
            diag[j] = a(j, j);
            // Householder reflector H = I − τ u uᵀ with H x = β e1 for x = A[j+1:, j] (LAPACK dlarfg).
            auto x = a.col(j).segment(j + 1, m);
            const double alpha = x[0], xnorm = m > 1 ? x.tail(m - 1).norm() : 0.0;
            double tau = 0, beta = alpha;
            if (xnorm != 0) {
                beta = -std::copysign(std::hypot(alpha, xnorm), alpha);
                tau = (beta - alpha) / beta;
                x.tail(m - 1) /= alpha - beta;
            }
            x[0] = 1;
            sub[j] = beta;
            // w = τ A u for the current trailing A = A_mem − V Wᵀ − W Vᵀ, then w −= (τ/2)(wᵀu) u.
            const double* trailing = a.data() + (j + 1) * n + (j + 1);
            auto y = w.head(m);
            if (m < kBlockedTridiagonalFromDim) {
                y.setZero();
                k.symv_columns(trailing, n, m, x.data(), 0, m, y.data());
            } else {
                partial.topRows(m).setZero();
                ForEachPiece(kSymvPieces, [&](int64_t p) {
                    // Equal-area pieces of the trailing triangle: column c0 = m (1 − √(1 − p/P)).
                    const auto edge = [&](int64_t q) {
                        return q == kSymvPieces
                                   ? m
                                   : static_cast<int64_t>(
                                         static_cast<double>(m) *
                                         (1.0 - std::sqrt(1.0 - static_cast<double>(q) / kSymvPieces)));
                    };
                    k.symv_columns(trailing, n, m, x.data(), edge(p), edge(p + 1), partial.col(p).data());
                });
                y = partial.col(0).head(m);
                for (int64_t p = 1; p < kSymvPieces; ++p) y += partial.col(p).head(m);
            }
            if (jj > 0) {
                const Eigen::VectorXd wu = wm.block(j + 1, 0, m, jj).transpose() * x;
                const Eigen::VectorXd vu = v.block(j + 1, 0, m, jj).transpose() * x;
                y -= v.block(j + 1, 0, m, jj) * wu + wm.block(j + 1, 0, m, jj) * vu;
            }
            y *= tau;
            y -= (0.5 * tau * y.dot(x)) * x;
            v.col(jj).segment(j + 1, m) = x;
            wm.col(jj).segment(j + 1, m) = y;
        }
        // The panel's reflectors on the trailing matrix, in fixed column blocks.
        const int64_t s = k0 + b, m = n - s;
        if (m <= 0) continue;
        const int64_t tasks = (m + kColsPerTask - 1) / kColsPerTask;
        ForEachPiece(tasks, [&](int64_t t) {
            k.syr2k_columns(a.data() + s * n + s, n, m, v.data() + s, wm.data() + s, n, b, t * kColsPerTask,
                            std::min(m, (t + 1) * kColsPerTask));
        });
    }
    diag[n - 1] = a(n - 1, n - 1);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es;
    es.computeFromTridiagonal(diag, sub, Eigen::EigenvaluesOnly);
    if (es.info() != Eigen::Success) throw Error("FID: eigenvalue solver failed");
    return es.eigenvalues();
}

// The Householder vector of x in place (LAPACK dlarfg): returns τ and sets *beta, so that (I − τ u uᵀ) x = β
// e1 with u = x after the call (u[0] = 1).
template <class Segment>
double Householder(Segment x, double* beta) {
    const int64_t m = x.size();
    const double alpha = x[0], xnorm = m > 1 ? x.tail(m - 1).norm() : 0.0;
    *beta = alpha;
    x[0] = 1;
    if (xnorm == 0) return 0.0;
    *beta = -std::copysign(std::hypot(alpha, xnorm), alpha);
    x.tail(m - 1) /= alpha - *beta;
    return (*beta - alpha) / *beta;
}

// Singular values (ascending) of the square d×d `a`, with an absolute error of a small multiple of ε‖a‖. From
// kBlockedTridiagonalFromDim dimensions a blocked Householder bidiagonalisation (LAPACK dgebrd / dlabrd,
// upper): panels of kTridiagonalPanel reflector pairs kept as A − U Yᵀ − X Vᵀ, so each column costs one
// Aᵀu and one A v over the trailing matrix (split over the cores in fixed pieces; every output entry is one
// piece's) and each panel two rank-k products (fixed column blocks); Eigen's bidiagonalisation runs its
// matrix-vector half on one core. The bidiagonal's values are the non-negative eigenvalues of its
// Golub–Kahan form, the zero-diagonal tridiagonal with off-diagonal (d1, e1, d2, e2, …, dn).
Eigen::VectorXd SingularValues(const Eigen::MatrixXd& input) {
    const kernels::Table& k = kernels::Best();
    const int64_t n = input.rows();
    Eigen::VectorXd values(n);
    if (n < kBlockedTridiagonalFromDim) {
        if (!k.singular_values(input.data(), n, values.data()))
            throw Error("FID: singular value solver failed");
        return values;
    }
    const double scale = input.cwiseAbs().maxCoeff();
    if (!(scale > 0)) {
        if (scale != 0) throw Error("FID: singular value solver failed");
        return Eigen::VectorXd::Zero(n);
    }
    Eigen::MatrixXd a = input / scale;
    const int64_t nb = kTridiagonalPanel;
    Eigen::VectorXd diag(n), super(n - 1), t(n);
    Eigen::MatrixXd u(n, nb), v(n, nb), x(n, nb), y(n, nb);
    for (int64_t k0 = 0; k0 < n; k0 += nb) {
        const int64_t b = std::min(nb, n - k0);
        u.setZero();
        v.setZero();
        x.setZero();
        y.setZero();
        for (int64_t ii = 0; ii < b; ++ii) {
            const int64_t i = k0 + ii, m = n - i;  // rows i…n−1; columns i+1…n−1 are m − 1
            // Column i under the panel's earlier reflector pairs, then its left reflector.
            if (ii > 0) {
                a.col(i).tail(m) -= u.block(i, 0, m, ii) * y.row(i).head(ii).transpose() +
                                    x.block(i, 0, m, ii) * v.row(i).head(ii).transpose();
            }
            auto ui = u.col(ii).segment(i, m);
            ui = a.col(i).tail(m);
            double beta = 0;
            const double tau_q = Householder(ui, &beta);
            diag[i] = beta;
            if (i == n - 1) break;
            // y_i = τq (Aᵀu − Y (Uᵀu) − V (Xᵀu)) over columns i+1…, Aᵀu in fixed column pieces.
            const int64_t c = m - 1;
            auto yi = y.col(ii).segment(i + 1, c);
            const double* right = a.data() + (i + 1) * n + i;  // A[i:, i+1:]
            const int64_t pieces = c * m < kParallelProductFrom ? 1 : kSymvPieces;
            ForEachPiece(pieces, [&](int64_t p) {
                k.gemv_t_columns(right, n, m, ui.data(), Edge(c, p, pieces), Edge(c, p + 1, pieces),
                                 yi.data());
            });
            if (ii > 0) {
                const Eigen::VectorXd uu = u.block(i, 0, m, ii).transpose() * ui;
                const Eigen::VectorXd xu = x.block(i, 0, m, ii).transpose() * ui;
                yi -= y.block(i + 1, 0, c, ii) * uu + v.block(i + 1, 0, c, ii) * xu;
            }
            yi *= tau_q;
            // Row i under the pairs so far (this left reflector included), then its right reflector.
            Eigen::VectorXd row = a.row(i).segment(i + 1, c).transpose();
            row -= y.block(i + 1, 0, c, ii + 1) * u.row(i).head(ii + 1).transpose() +
                   v.block(i + 1, 0, c, ii) * x.row(i).head(ii).transpose();
            auto vi = v.col(ii).segment(i + 1, c);
            vi = row;
            const double tau_p = Householder(vi, &beta);
            super[i] = beta;
            // x_i = τp (A v − U (Yᵀv) − X (Vᵀv)) over rows i+1…, A v in fixed row pieces.
            auto xi = x.col(ii).segment(i + 1, c);
            const double* lower = a.data() + (i + 1) * n + (i + 1);  // A[i+1:, i+1:]
            ForEachPiece(pieces, [&](int64_t p) {
                k.gemv_n_rows(lower, n, c, vi.data(), Edge(c, p, pieces), Edge(c, p + 1, pieces), xi.data());
            });
            const Eigen::VectorXd yv = y.block(i + 1, 0, c, ii + 1).transpose() * vi;
            xi -= u.block(i + 1, 0, c, ii + 1) * yv;
            if (ii > 0) {
                const Eigen::VectorXd vv = v.block(i + 1, 0, c, ii).transpose() * vi;
                xi -= x.block(i + 1, 0, c, ii) * vv;
            }
            xi *= tau_p;
        }
        // The panel's pairs on the trailing matrix: A[s:, s:] −= U Yᵀ + X Vᵀ, in fixed column blocks.
        const int64_t s = k0 + b, m = n - s;
        if (m <= 0) continue;
        const int64_t tasks = (m + kColsPerTask - 1) / kColsPerTask;
        ForEachPiece(tasks, [&](int64_t task) {
            k.rank2k_columns(a.data() + s * n + s, n, m, u.data() + s, y.data() + s, x.data() + s,
                             v.data() + s, n, b, task * kColsPerTask, std::min(m, (task + 1) * kColsPerTask));
        });
    }
    Eigen::VectorXd gk_diag = Eigen::VectorXd::Zero(2 * n), gk_sub(2 * n - 1);
    for (int64_t i = 0; i < n; ++i) {
        gk_sub[2 * i] = diag[i];
        if (i + 1 < n) gk_sub[2 * i + 1] = super[i];
    }
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es;
    es.computeFromTridiagonal(gk_diag, gk_sub, Eigen::EigenvaluesOnly);
    if (es.info() != Eigen::Success) throw Error("FID: singular value solver failed");
    return scale * es.eigenvalues().tail(n).cwiseMax(0.0);
}

// A square-root factor B of a covariance (B Bᵀ = Σ up to rounding) and how far Σ is from semi-definite.
struct Factor {
    Eigen::MatrixXd b;
    bool lower = false;     // B is Cholesky's lower-triangular L (else Pᵀ L √D)
    bool negative = false;  // a pivot below zero beyond rounding: Σ is not PSD
};

Factor FactorCovariance(const Eigen::MatrixXd& sigma) {
    const kernels::Table& k = kernels::Best();
    const int64_t d = sigma.rows();
    Factor f;
    f.b.resize(d, d);
    f.lower = k.cholesky(sigma.data(), d, f.b.data());
    if (f.lower) return f;
    double lo = 0, hi = 0;
    k.semidefinite_factor(sigma.data(), d, f.b.data(), &lo, &hi);
    f.negative = lo < -64.0 * static_cast<double>(d) * std::numeric_limits<double>::epsilon() * std::abs(hi);
    return f;
}

// The imaginary part scipy's sqrtm shows when a covariance is not PSD: √(−μ_min) over the eigenvalues of
// Bᵀ S B (similar to S·B Bᵀ), B the factor of the other covariance and S the indefinite one.
double ImaginaryPart(const Eigen::MatrixXd& s, const Eigen::MatrixXd& b) {
    const kernels::Table& k = kernels::Best();
    const int64_t d = s.rows();
    Eigen::MatrixXd c = ProductTn(b, s * b);
    c = 0.5 * (c + c.transpose()).eval();
    Eigen::VectorXd mu(d);
    if (!k.symmetric_eigenvalues(c.data(), d, mu.data())) throw Error("FID: eigenvalue solver failed");
    const double floor =
        64.0 * static_cast<double>(d) * std::numeric_limits<double>::epsilon() * mu.cwiseAbs().maxCoeff();
    return mu.minCoeff() < -floor ? std::sqrt(-mu.minCoeff()) : 0.0;
}

// `fid_base` = ‖μ1 − μ2‖² + tr Σ1 + tr Σ2 (the unregularised traces), for kAuto's error test.
double TraceSqrtProductImpl(const Eigen::MatrixXd& sigma1, const Eigen::MatrixXd& sigma2, double fid_base,
                            double* imaginary, SqrtMethod method, bool* used_singular_values) {
    const int64_t d = sigma1.rows();
    Factor f1, f2;
    tbb::parallel_invoke([&] { f1 = FactorCovariance(sigma1); }, [&] { f2 = FactorCovariance(sigma2); });
    if (imaginary) {
        *imaginary = f2.negative   ? ImaginaryPart(sigma2, f1.b)
                     : f1.negative ? ImaginaryPart(sigma1, f2.b)
                                   : 0.0;
    }
    // Mᵀ = B1ᵀ B2 in column-major storage is M = B2ᵀ B1 row-major: the rows the Gram kernel takes for Mᵀ M.
    const Eigen::MatrixXd mt = ProductTn(f1.b, f2.b, f1.lower);
    if (method == SqrtMethod::kEigenvalues || (method == SqrtMethod::kAuto && d > kExactUpToDim)) {
        // Lower triangle only: all the solver reads.
        const Eigen::VectorXd mu = SymmetricEigenvalues(GramLower(mt.data(), d, d, nullptr));
        const double trace = mu.cwiseMax(0.0).cwiseSqrt().sum();
        if (method == SqrtMethod::kEigenvalues) {
            if (used_singular_values) *used_singular_values = false;
            return trace;
        }
        // An eigenvalue μ of C carries an error of about δ = ε‖C‖ (backward-stable solver), so √μ is off by
        // up to min(√δ, δ/√μ): keep this path only when the sum of those is far below the FID.
        const double delta = 4.0 * std::numeric_limits<double>::epsilon() * mu.cwiseAbs().maxCoeff();
        double error = 0;
        for (int64_t i = 0; i < d; ++i) {
            error += std::min(std::sqrt(delta), delta / std::sqrt(std::max(mu[i], delta)));
        }
        if (2.0 * error <= kFastPathTolerance * std::abs(fid_base - 2.0 * trace)) {
            if (used_singular_values) *used_singular_values = false;
            return trace;
        }
    }
    if (used_singular_values) *used_singular_values = true;
    return SingularValues(mt).sum();
}

}  // namespace

double TraceSqrtProduct(const Eigen::MatrixXd& sigma1, const Eigen::MatrixXd& sigma2, double* imaginary,
                        SqrtMethod method) {
    return TraceSqrtProductImpl(sigma1, sigma2, sigma1.trace() + sigma2.trace(), imaginary, method, nullptr);
}

FidResult FrechetDistance(const Moments& a, const Moments& b, const FidOptions& options) {
    if (a.mean.size() != b.mean.size()) {
        throw Error("FID: feature dimensions differ (" + std::to_string(a.mean.size()) + " vs " +
                    std::to_string(b.mean.size()) + ")");
    }
    const int64_t d = a.mean.size();
    FidResult r;
    r.mean_term = (a.mean - b.mean).squaredNorm();
    r.regularised = options.force_regularise || a.count - 1 < d || b.count - 1 < d;
    Eigen::MatrixXd s1 = a.cov, s2 = b.cov;
    if (r.regularised) {
        s1.diagonal().array() += options.eps;
        s2.diagonal().array() += options.eps;
    }
    const double fid_base = r.mean_term + a.cov.trace() + b.cov.trace();
    r.trace_sqrt = TraceSqrtProductImpl(s1, s2, fid_base, &r.imaginary, options.method, &r.singular_values);
    if (r.imaginary > options.imaginary_tol) {
        throw Error("FID: imaginary component " + std::to_string(r.imaginary) +
                    " in √(Σ1 Σ2) (a covariance is not positive semi-definite)");
    }
    // As in the reference, the offset enters only the square root, not the traces.
    r.fid = fid_base - 2.0 * r.trace_sqrt;
    return r;
}

}  // namespace gh::eval
