"""Generates tests/data/eval/fid_hard_golden.npz once: FIDs that float64 arithmetic finds hard, with their
value in 50-digit arithmetic (mpmath), so the C++ FID's exactness is checked where it matters.

usage: python scripts/make_fid_hard_golden.py [OUT.npz]   (needs numpy, scipy and mpmath; the result is committed)

The cases are two nearly identical feature sets (b = a's latent factors plus a 3–5% perturbation) whose
covariance eigenvalues span twelve orders of magnitude (column scales 1 … 1e-6), so the FID (≈ 1.7e-5) is
the small difference of terms of size ≈ 1 and tr √(Σ1 Σ2) depends on eigenvalues down to 1e-12:
`graded` keeps the scales on the feature axes (scipy's Schur sqrtm does well there); `rotated` mixes them by a
random orthogonal matrix (scipy's sqrtm loses ~1e-3 of the FID there). Each case i stores `a_i`, `b_i`
(float32, N×D), and the arrays `names`, `fid_exact` and `trace_sqrt_exact` (float64 roundings of the 50-digit
values computed from the float32 data: unbiased covariances, tr √(Σ1 Σ2) = Σ √ eig(√Σ1 Σ2 √Σ1)), `fid_scipy`
(the MDM / T2M reference of scripts/make_fid_golden.py, for comparison) and `fid_exact_text` (the 50-digit
values as strings), plus the numpy / scipy / mpmath versions.
"""
import os
import sys

import mpmath as mp
import numpy as np
import scipy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from make_fid_golden import reference_fid  # noqa: E402

DIGITS = 50


def exact(a, b):
    """FID and tr √(Σ1 Σ2) of the float32 data in DIGITS-digit arithmetic. The symmetric form squares the
    eigenvalues (down to 1e-24 here), which 50 digits hold with 25 to spare."""
    mp.mp.dps = DIGITS

    def moments(x):
        n, d = x.shape
        rows = [[mp.mpf(float(v)) for v in row] for row in x.astype(np.float64)]
        mu = [mp.fsum(rows[r][c] for r in range(n)) / n for c in range(d)]
        centred = [[rows[r][c] - mu[c] for c in range(d)] for r in range(n)]
        cov = mp.matrix(d, d)
        for p in range(d):
            for q in range(p, d):
                cov[p, q] = cov[q, p] = mp.fsum(centred[r][p] * centred[r][q] for r in range(n)) / (n - 1)
        return mu, cov

    (mu1, s1), (mu2, s2) = moments(a), moments(b)
    d = a.shape[1]
    e, q = mp.eigsy(s1)
    root = q * mp.diag([mp.sqrt(max(v, 0)) for v in e]) * q.T
    ev = mp.eigsy(root * s2 * root, eigvals_only=True)
    tr = mp.fsum(mp.sqrt(max(v, 0)) for v in ev)
    fid = (mp.fsum((mu1[k] - mu2[k]) ** 2 for k in range(d)) + mp.fsum(s1[k, k] for k in range(d))
           + mp.fsum(s2[k, k] for k in range(d)) - 2 * tr)
    return fid, tr, (min(e), max(e))


def cases(rng):
    n, d = 300, 16
    scale = np.logspace(0, -6, d)  # standard deviations: variances from 1 to 1e-12
    # Perturbations chosen so both FIDs are ≈ 1.7e-5.
    for name, perturbation in (("graded", 0.045), ("rotated", 0.027)):
        z = rng.normal(0, 1, (n, d))
        w = rng.normal(0, 1, (n, d))
        q = np.linalg.qr(rng.normal(0, 1, (d, d)))[0] if name == "rotated" else np.eye(d)
        yield name, (z * scale) @ q, ((z + perturbation * w) * scale) @ q


def main(out):
    rng = np.random.default_rng(20261314)
    arrays, names, fids, traces, scipys, texts = {}, [], [], [], [], []
    for i, (name, a, b) in enumerate(cases(rng)):
        a = a.astype(np.float32)
        b = b.astype(np.float32)
        fid, tr, (lo, hi) = exact(a, b)
        ref = float(np.real(reference_fid(a, b)[0]))
        arrays[f"a_{i}"], arrays[f"b_{i}"] = a, b
        names.append(name)
        fids.append(float(fid))
        traces.append(float(tr))
        scipys.append(ref)
        texts.append(mp.nstr(fid, DIGITS))
        print(f"{name:8s} N={a.shape[0]} D={a.shape[1]} eig(Σ1) {mp.nstr(lo, 3)} … {mp.nstr(hi, 3)}  "
              f"fid {mp.nstr(fid, 20)}  scipy {ref:.17g} (rel {abs(ref - float(fid)) / float(fid):.1e})")
    np.savez_compressed(out, names=np.array(names), fid_exact=np.array(fids), trace_sqrt_exact=np.array(traces),
                        fid_scipy=np.array(scipys), fid_exact_text=np.array(texts),
                        versions=np.array([f"numpy {np.__version__}", f"scipy {scipy.__version__}",
                                           f"mpmath {mp.__version__}"]), **arrays)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "tests/data/eval/fid_hard_golden.npz")
