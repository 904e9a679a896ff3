"""Generates tests/data/eval/fid_golden.npz once with the scipy reference FID (MDM / T2M
`calculate_frechet_distance`, implemented verbatim below), so the C++ FID can be checked against it.

usage: python scripts/make_fid_golden.py [OUT.npz]   (needs numpy + scipy; the result is committed)

Each case i stores `a_i`, `b_i` (float32 features, N×D; the reference casts to float64), and the arrays
`names` (cases), `fid` (float64), `regularised` (bool: the reference took the 1e-6·I retry), `fid_offset`
(float64: the reference's own retry branch taken unconditionally, i.e. 1e-6·I added to both covariances
inside the square root only — what evalfid reports when a covariance is singular by construction, N−1 < D),
`fid_exact` (float64: the same FID in 60-digit arithmetic with mpmath, when it is installed; regularised
exactly when evalfid regularises) and `scipy_version`.
"""
import sys

import numpy as np
import scipy
from scipy import linalg


def calculate_frechet_distance(mu1, sigma1, mu2, sigma2, eps=1e-6, force_retry=False):
    """The reference, as in MDM / T2M (from pytorch-fid), returning whether the retry was taken.
    `force_retry` (ours, default off) takes the reference's own retry branch unconditionally."""
    mu1 = np.atleast_1d(mu1)
    mu2 = np.atleast_1d(mu2)
    sigma1 = np.atleast_2d(sigma1)
    sigma2 = np.atleast_2d(sigma2)
    assert mu1.shape == mu2.shape
    assert sigma1.shape == sigma2.shape
    diff = mu1 - mu2
    covmean, _ = linalg.sqrtm(sigma1.dot(sigma2), disp=False)
    regularised = False
    if force_retry or not np.isfinite(covmean).all():
        offset = np.eye(sigma1.shape[0]) * eps
        covmean = linalg.sqrtm((sigma1 + offset).dot(sigma2 + offset))
        regularised = True
    if np.iscomplexobj(covmean):
        if not np.allclose(np.diagonal(covmean).imag, 0, atol=1e-3):
            m = np.max(np.abs(covmean.imag))
            raise ValueError("Imaginary component {}".format(m))
        covmean = covmean.real
    tr_covmean = np.trace(covmean)
    return diff.dot(diff) + np.trace(sigma1) + np.trace(sigma2) - 2 * tr_covmean, regularised


def reference_fid(a, b, force_retry=False):
    a = a.astype(np.float64)
    b = b.astype(np.float64)
    return calculate_frechet_distance(a.mean(0), np.cov(a, rowvar=False), b.mean(0), np.cov(b, rowvar=False),
                                      force_retry=force_retry)


def exact_fid(a, b, retry):
    """The same quantity in 60-digit arithmetic (mpmath, when installed) from the float32 data: the ground
    truth that shows how far float64 rounding moves scipy and us on the near-singular cases."""
    import mpmath as mp
    mp.mp.dps = 60

    def moments(x):
        n, d = x.shape
        X = mp.matrix(x.astype(np.float64).tolist())
        mu = [mp.fsum(X[r, c] for r in range(n)) / n for c in range(d)]
        C = mp.matrix(d, d)
        for p in range(d):
            for q in range(p, d):
                C[p, q] = C[q, p] = mp.fsum((X[r, p] - mu[p]) * (X[r, q] - mu[q]) for r in range(n)) / (n - 1)
        return mu, C

    (mu1, s1), (mu2, s2) = moments(a), moments(b)
    d = a.shape[1]
    off = mp.mpf("1e-6") if retry else 0
    e, q = mp.eigsy(s1 + off * mp.eye(d))
    root = q * mp.diag([mp.sqrt(max(v, 0)) for v in e])
    ev = mp.eigsy(root.T * (s2 + off * mp.eye(d)) * root, eigvals_only=True)
    tr = mp.fsum(mp.sqrt(max(v, 0)) for v in ev)
    fid = (mp.fsum((mu1[k] - mu2[k]) ** 2 for k in range(d)) + mp.fsum(s1[k, k] for k in range(d))
           + mp.fsum(s2[k, k] for k in range(d)) - 2 * tr)
    return float(fid)


def cases(rng):
    n, d = 200, 16
    yield "random", rng.normal(0, 1, (n, d)), rng.normal(0.3, 1.2, (n, d))
    yield "random_shifted", rng.normal(0, 1, (n, d)), rng.normal(2.0, 0.5, (n, d))
    mix = rng.normal(0, 1, (d, d))
    yield "correlated", rng.normal(0, 1, (n, d)) @ mix, rng.normal(0.1, 1, (n, d)) @ mix.T
    # Column scales over seven decades: condition number ~1e14 in the covariances.
    scale = np.logspace(-4, 3, d)
    yield "ill_conditioned", rng.normal(0, 1, (n, d)) * scale, rng.normal(0.05, 1, (n, d)) * scale[::-1]
    # Nearly collinear: 4 latent factors plus 1e-5 noise.
    load = rng.normal(0, 1, (4, d))
    yield ("near_collinear", rng.normal(0, 1, (n, 4)) @ load + 1e-5 * rng.normal(0, 1, (n, d)),
           rng.normal(0, 1, (n, 4)) @ load + 1e-5 * rng.normal(0, 1, (n, d)))
    # Exactly rank-deficient: 6 latent factors over 3 distinct loadings, no noise (rank 3 of 16).
    yield "rank_deficient", rng.normal(0, 1, (n, 6)) @ load.repeat(2, 0)[:6], rng.normal(0, 1, (n, 6)) @ load.repeat(2, 0)[:6]
    # Fewer samples than dimensions (N−1 < D): singular covariances.
    yield "few_samples", rng.normal(0, 1, (10, d)), rng.normal(0.5, 1, (12, d))


def main(out):
    rng = np.random.default_rng(20261213)
    try:
        import mpmath  # noqa: F401
        have_mp = True
    except ImportError:
        have_mp = False
    arrays, names, fids, regs, offs, exact = {}, [], [], [], [], []
    for i, (name, a, b) in enumerate(cases(rng)):
        a = a.astype(np.float32)
        b = b.astype(np.float32)
        fid, reg = reference_fid(a, b)
        arrays[f"a_{i}"], arrays[f"b_{i}"] = a, b
        names.append(name)
        fids.append(float(np.real(fid)))
        offs.append(float(np.real(reference_fid(a, b, force_retry=True)[0])))
        # evalfid regularises when N − 1 < D (see lib/eval/fid.h); the exact value follows the same rule.
        if have_mp:
            exact.append(exact_fid(a, b, retry=min(a.shape[0], b.shape[0]) - 1 < a.shape[1]))
        regs.append(reg)
        print(f"{name:16s} N={a.shape[0]:4d},{b.shape[0]:4d} D={a.shape[1]} fid={fids[-1]:.12g} "
              f"offset={offs[-1]:.12g} regularised={reg}")
    extra = {"fid_exact": np.array(exact)} if have_mp else {}
    np.savez_compressed(out, **extra, names=np.array(names), fid=np.array(fids), regularised=np.array(regs), fid_offset=np.array(offs),
                        scipy_version=np.array(scipy.__version__), **arrays)
    print(f"wrote {out} (scipy {scipy.__version__})")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "tests/data/eval/fid_golden.npz")
