#!/usr/bin/env python3
"""Independent-reader check of the Gaussian PLY layout (DESIGN.md §2), registered in CTest.

Usage: check_gaussian_ply.py PATH/TO/gaussian_ply_write_tool

1. For SH degrees 0..3 the tool writes its synthetic cloud; plyfile reads it and we check the format, the
   exact INRIA property order and float32 types, the f_rest count, the binding types and every value against
   the formula the tool documents (recomputed here).
2. Files written by plyfile (ascii, big-endian, shuffled order, unknown extras, unnormalised quaternions, and
   the committed fixture) go through the tool's --roundtrip; plyfile reads the result and every value must
   match.
"""
import os
import subprocess
import sys
import tempfile

import numpy as np
from plyfile import PlyData, PlyElement

HERE = os.path.dirname(os.path.abspath(__file__))
FIXTURE = os.path.join(HERE, "..", "data", "ply", "gauss_deg1_shuffled.ply")
N = 11
BINDING = [("part", "u1"), ("bind_face", "i4"), ("bind_b0", "f4"), ("bind_b1", "f4"), ("bind_offset", "f4")]

failures = []
checks = 0


def check(cond, what):
    global checks
    checks += 1
    if not cond:
        failures.append(what)
        print(f"FAIL: {what}", file=sys.stderr)


def same_type(dtype, want):
    """Same kind and size, whatever the byte order."""
    want = np.dtype(want)
    return dtype.kind == want.kind and dtype.itemsize == want.itemsize


def inria_names(degree):
    k = (degree + 1) ** 2
    return (["x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2"] +
            [f"f_rest_{i}" for i in range(3 * (k - 1))] +
            ["opacity", "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"])


def V(n, j):
    # The tool's formula, in float64 then rounded to float32 like the C++ static_cast<float>.
    return np.float32(((31 * n + 17 * j) % 97) / 32.0 - 1.5)


def expected_synthetic(degree):
    k = (degree + 1) ** 2
    cols = {name: np.zeros(N, "f4") for name in inria_names(degree)}
    for n in range(N):
        for i, axis in enumerate("xyz"):
            cols[axis][n] = V(n, i)
        for c in range(3):
            cols[f"f_dc_{c}"][n] = V(n, 100 + c)
            for kk in range(1, k):
                # Channel-major on disk: all R coefficients 1..K-1, then G, then B.
                cols[f"f_rest_{c * (k - 1) + kk - 1}"][n] = V(n, 100 + 3 * kk + c)
        cols["opacity"][n] = V(n, 20)
        for c in range(3):
            cols[f"scale_{c}"][n] = V(n, 30 + c)
        for i in range(4):
            cols[f"rot_{i}"][n] = V(n, 40 + i) + (np.float32(4.0) if i == 0 else np.float32(0.0))
    cols["part"] = np.array([n % 6 for n in range(N)], "u1")
    cols["bind_face"] = np.array([1000 * n - 3 for n in range(N)], "i4")
    cols["bind_b0"] = np.array([V(n, 50) for n in range(N)], "f4")
    cols["bind_b1"] = np.array([V(n, 51) for n in range(N)], "f4")
    cols["bind_offset"] = np.array([V(n, 52) for n in range(N)], "f4")
    return cols


def check_written_by_tool(tool, tmp):
    for degree in range(4):
        path = os.path.join(tmp, f"synthetic_deg{degree}.ply")
        subprocess.run([tool, path, str(degree)], check=True)
        ply = PlyData.read(path)
        tag = f"degree {degree}"
        check(not ply.text and ply.byte_order == "<", f"{tag}: format is binary_little_endian")
        check([e.name for e in ply.elements] == ["vertex"], f"{tag}: one element named vertex")
        v = ply["vertex"]
        check(v.count == N, f"{tag}: {N} rows")
        names = [p.name for p in v.properties]
        want = inria_names(degree) + [name for name, _ in BINDING]
        check(names == want, f"{tag}: property order {names}")
        rest = [n for n in names if n.startswith("f_rest_")]
        check(len(rest) == [0, 9, 24, 45][degree], f"{tag}: {len(rest)} f_rest properties")
        for name in inria_names(degree):
            check(same_type(v[name].dtype, "f4"), f"{tag}: {name} is float32")
        for name, dtype in BINDING:
            check(same_type(v[name].dtype, dtype), f"{tag}: {name} is {dtype}, got {v[name].dtype}")
        expected = expected_synthetic(degree)
        for name in ["nx", "ny", "nz"]:
            check(np.all(v[name] == 0), f"{tag}: {name} is zero")
        for name, values in expected.items():
            check(np.array_equal(v[name], values), f"{tag}: values of {name}: {v[name]} != {values}")
        check(ply.comments == [f"gaussian_ply_write_tool degree {degree}"], f"{tag}: comments {ply.comments}")


def plyfile_inputs(tmp):
    """Files written by plyfile in layouts our writer never produces. Returns [(path, columns)]."""
    rng = np.random.default_rng(11)
    out = []
    for degree, text, order, binding, shuffle, extras in [
        (2, True, "=", True, True, {"confidence": "f8", "tag": "i2"}),
        (3, False, ">", False, False, {"label": "u4"}),
        (0, False, "<", True, True, {}),
    ]:
        n = 7
        cols = {}
        for name in inria_names(degree):
            cols[name] = rng.uniform(-2, 2, n).astype("f4")
        cols["rot_0"] += np.float32(3.0)
        if binding:
            cols["part"] = rng.integers(0, 6, n).astype("u1")
            cols["bind_face"] = rng.integers(-5, 20000, n).astype("i4")
            for name in ["bind_b0", "bind_b1", "bind_offset"]:
                cols[name] = rng.uniform(0, 1, n).astype("f4")
        for name, dtype in extras.items():
            if dtype.startswith("f"):
                cols[name] = rng.uniform(-1, 1, n).astype(dtype)
            else:
                cols[name] = rng.integers(0, 30000, n).astype(dtype)
        names = list(cols)
        if shuffle:
            names = list(rng.permutation(names))
        arr = np.empty(n, dtype=[(name, cols[name].dtype.str) for name in names])
        for name in names:
            arr[name] = cols[name]
        path = os.path.join(tmp, f"plyfile_deg{degree}_{'ascii' if text else order}.ply")
        PlyData([PlyElement.describe(arr, "vertex")], text=text, byte_order=order,
                comments=["written by plyfile"]).write(path)
        out.append((path, degree, list(extras), binding))
    return out


def check_roundtrip(tool, tmp):
    inputs = plyfile_inputs(tmp)
    fixture = PlyData.read(FIXTURE)
    extras_fixture = [p.name for p in fixture["vertex"].properties if p.name in ("confidence", "segment_id")]
    inputs.append((FIXTURE, 1, extras_fixture, True))
    for path, degree, extras, binding in inputs:
        tag = f"roundtrip {os.path.basename(path)}"
        out = os.path.join(tmp, "rt_" + os.path.basename(path))
        subprocess.run([tool, "--roundtrip", path, out], check=True)
        src = PlyData.read(path)["vertex"]
        extras = [p.name for p in src.properties if p.name in extras]  # kept in the input's order
        ply = PlyData.read(out)
        v = ply["vertex"]
        check(not ply.text and ply.byte_order == "<", f"{tag}: binary_little_endian")
        names = [p.name for p in v.properties]
        want = inria_names(degree) + ([name for name, _ in BINDING] if binding else []) + extras
        check(names == want, f"{tag}: property order {names}")
        check(v.count == src.count, f"{tag}: row count")
        q = np.stack([src[f"rot_{i}"].astype("f8") for i in range(4)], axis=1)
        qn = (q / np.sqrt((q * q).sum(axis=1, keepdims=True))).astype("f4")
        for name in want:
            got = v[name]
            if name in ("nx", "ny", "nz"):
                check(np.all(got == 0), f"{tag}: {name} written as zeros")
            elif name.startswith("rot_"):
                check(np.allclose(got, qn[:, int(name[-1])], rtol=0, atol=1e-7), f"{tag}: {name} normalised")
            else:
                # Everything else is identical, extras keeping the type they had.
                check(np.array_equal(got, src[name]), f"{tag}: values of {name}")
                if name in extras:
                    check(same_type(got.dtype, src[name].dtype), f"{tag}: extra {name} keeps its type")
        check(ply.comments == PlyData.read(path).comments, f"{tag}: comments carried")


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    tool = sys.argv[1]
    with tempfile.TemporaryDirectory(prefix="gh_gaussian_ply_") as tmp:
        check_written_by_tool(tool, tmp)
        check_roundtrip(tool, tmp)
    print(f"check_gaussian_ply: {checks - len(failures)} passed, {len(failures)} failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
