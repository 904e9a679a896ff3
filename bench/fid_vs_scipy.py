"""FID speed: evalfid (the real binary, NPZ reading included) against numpy + scipy's reference on the same data.

usage: python bench/fid_vs_scipy.py EVALFID_BINARY [--json OUT.json] [N D [N D ...]]
       (default sizes: 10000 512 and 50000 2048)

For each size it writes two float32 feature sets (N×D) to a temporary folder, runs `evalfid --real --gen` and
times it end to end (process start, NPZ reading, both covariances, the FID, the diversity pairs, JSON writing),
then times the reference on the arrays already in memory (float64 means, np.cov, `calculate_frechet_distance`
with scipy.linalg.sqrtm — I/O excluded, which favours scipy), and prints both, the ratio and whether the two
FIDs agree. Uses the Python it runs under (it needs numpy and scipy: the .venv of `make deps`). With --json, also
writes one record per size, `fid_end_to_end_vs_scipy` (the seconds of both sides, the ratios and the FIDs'
relative difference), which bench/collect.py folds into results.json.
"""
import json
import os
import re
import subprocess
import sys
import tempfile
import time

import numpy as np
import scipy
from scipy import linalg


def calculate_frechet_distance(mu1, sigma1, mu2, sigma2, eps=1e-6):
    # The MDM / T2M reference, verbatim (scripts/make_fid_golden.py).
    diff = mu1 - mu2
    covmean, _ = linalg.sqrtm(sigma1.dot(sigma2), disp=False)
    if not np.isfinite(covmean).all():
        offset = np.eye(sigma1.shape[0]) * eps
        covmean = linalg.sqrtm((sigma1 + offset).dot(sigma2 + offset))
    if np.iscomplexobj(covmean):
        if not np.allclose(np.diagonal(covmean).imag, 0, atol=1e-3):
            raise ValueError("Imaginary component {}".format(np.max(np.abs(covmean.imag))))
        covmean = covmean.real
    return diff.dot(diff) + np.trace(sigma1) + np.trace(sigma2) - 2 * np.trace(covmean)


def scipy_fid(a, b):
    a = a.astype(np.float64)
    b = b.astype(np.float64)
    return calculate_frechet_distance(a.mean(0), np.cov(a, rowvar=False), b.mean(0), np.cov(b, rowvar=False))


def main(binary, sizes, repeats=3, json_out=None):
    print(f"numpy {np.__version__}, scipy {scipy.__version__}, {os.cpu_count()} cores")
    records = []
    rng = np.random.default_rng(0)
    with tempfile.TemporaryDirectory() as d:
        for n, dim in sizes:
            # Correlated features, like an encoder's: a random mixing of independent normals.
            mix = rng.normal(0, 1 / np.sqrt(dim), (dim, dim)).astype(np.float32)
            a = rng.standard_normal((n, dim), dtype=np.float32) @ mix
            b = (rng.standard_normal((n, dim), dtype=np.float32) * 1.1 + 0.05) @ mix
            pa, pb, out = os.path.join(d, "a.npz"), os.path.join(d, "b.npz"), os.path.join(d, "m.json")
            np.savez(pa, features=a)
            np.savez(pb, features=b)
            # Best of `repeats` for both sides: the machine is shared, and the minimum is the least disturbed run.
            ours_fid = ref = float("inf")
            runs = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                r = subprocess.run([binary, "--real", pa, "--gen", pb, "-o", out, "-v"], check=True,
                                   capture_output=True, text=True)
                runs.append(time.perf_counter() - t0)
                # -v reports the FID's own time ("evalfid: FID (avx2 kernels): 0.147 s"): compute vs compute.
                m = re.search(r"FID \(.*\): ([0-9.]+) s", r.stderr)
                if m:
                    ours_fid = min(ours_fid, float(m.group(1)))
            ours = min(runs)
            fid_ours = json.load(open(out))["fid"]
            for _ in range(repeats if n * dim <= 10_000_000 else 1):  # scipy's 2048-d sqrtm takes minutes
                t0 = time.perf_counter()
                fid_ref = float(np.real(scipy_fid(a, b)))
                ref = min(ref, time.perf_counter() - t0)
            rel = abs(fid_ours - fid_ref) / abs(fid_ref)
            print(f"N={n:6d} D={dim:5d}  evalfid {ours:8.3f} s (incl. I/O), {ours_fid:8.3f} s (FID only)   "
                  f"numpy+scipy {ref:8.3f} s (compute only) [best of {repeats}]   "
                  f"ratio {ref / ours:5.2f}x end to end, {ref / ours_fid:5.2f}x compute   "
                  f"fid {fid_ours:.6f} vs {fid_ref:.6f} (rel {rel:.1e})")
            records.append({"name": "fid_end_to_end_vs_scipy", "n": n, "dim": dim, "runs": repeats,
                            "evalfid_s": ours, "evalfid_fid_s": ours_fid, "scipy_s": ref,
                            "ratio": ref / ours, "ratio_compute": ref / ours_fid, "ms_min": 1e3 * ours,
                            "ms_median": 1e3 * sorted(runs)[len(runs) // 2],
                            "fid_rel_diff": rel, "numpy": np.__version__, "scipy": scipy.__version__})
    if json_out:
        with open(json_out, "w") as f:
            json.dump({"records": records}, f, indent=2)


if __name__ == "__main__":
    argv = sys.argv[2:]
    out = None
    if "--json" in argv:
        i = argv.index("--json")
        out = argv[i + 1]
        del argv[i:i + 2]
    args = [int(v) for v in argv] or [10000, 512, 50000, 2048]
    main(sys.argv[1], list(zip(args[0::2], args[1::2])), json_out=out)
