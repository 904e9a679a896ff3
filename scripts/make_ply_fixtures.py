#!/usr/bin/env python3
"""Writes the small PLY fixtures in tests/data/ply/ with plyfile, an independent PLY implementation.

Run once (the outputs are committed):  .venv/bin/python scripts/make_ply_fixtures.py
Outputs:
  mesh_le.ply, mesh_be.ply, mesh_ascii.ply  the same square pyramid in the three formats: a vertex element
                                            with a property of every PLY type, a face element with two list
                                            properties (uchar→int indices, ushort→double weights)
  gauss_deg1_shuffled.ply                   a 3DGS file of SH degree 1 in a shuffled property order, with
                                            unnormalised quaternions, binding extras and two unknown properties
  expected.json                             every value above, plus the in-memory layout the Gaussian reader
                                            must produce (coefficient-major SH, normalised quaternions)
"""
import json
import os
import sys

import numpy as np
from plyfile import PlyData, PlyElement

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "data", "ply")


def mesh():
    vertex_dtype = [("x", "f4"), ("y", "f4"), ("z", "f4"), ("red", "u1"), ("green", "u1"), ("blue", "u1"),
                    ("quality", "f8"), ("id", "i4"), ("flags", "u2"), ("level", "i2"), ("tag", "i1"),
                    ("serial", "u4")]
    v = np.zeros(5, dtype=vertex_dtype)
    v["x"] = [-1.0, 1.0, 1.0, -1.0, 0.1]
    v["y"] = [0.0, 0.0, 0.0, 0.0, 1.7]
    v["z"] = [-1.0, -1.0, 1.0, 1.0, 1.0 / 3.0]
    v["red"] = [0, 255, 128, 1, 77]
    v["green"] = [10, 20, 30, 40, 50]
    v["blue"] = [255, 254, 253, 252, 251]
    v["quality"] = [1e-300, -2.5, 1.0 / 3.0, 1e300, 0.1]
    v["id"] = [-2147483648, 2147483647, 0, -1, 123456]
    v["flags"] = [0, 65535, 1, 32768, 4242]
    v["level"] = [-32768, 32767, -1, 0, 1000]
    v["tag"] = [-128, 127, 0, -1, 5]
    v["serial"] = [0, 4294967295, 1, 2147483648, 99]
    faces = [[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4], [0, 3, 2, 1]]
    f = np.empty(len(faces), dtype=[("vertex_indices", "O"), ("weights", "O")])
    f["vertex_indices"] = [np.array(x, dtype="i4") for x in faces]
    f["weights"] = [np.array([0.5] * len(x) + ([0.125] if i == 4 else []), dtype="f8")
                    for i, x in enumerate(faces)]
    f["weights"][0] = np.array([], dtype="f8")  # an empty list
    elements = [
        PlyElement.describe(v, "vertex"),
        PlyElement.describe(f, "face", len_types={"vertex_indices": "u1", "weights": "u2"},
                            val_types={"vertex_indices": "i4", "weights": "f8"}),
    ]
    expected = {
        "comments": ["made by scripts/make_ply_fixtures.py", "square pyramid"],
        "obj_info": ["fixture 1"],
        "vertex": {name: v[name].tolist() for name, _ in vertex_dtype},
        "vertex_types": {name: t for name, t in vertex_dtype},
        "face": {"vertex_indices": [list(map(int, x)) for x in f["vertex_indices"]],
                 "weights": [list(map(float, x)) for x in f["weights"]]},
    }
    for name, text, order in [("mesh_le.ply", False, "<"), ("mesh_be.ply", False, ">"),
                              ("mesh_ascii.ply", True, "=")]:
        PlyData(elements, text=text, byte_order=order, comments=expected["comments"],
                obj_info=expected["obj_info"]).write(os.path.join(OUT, name))
    return expected


def gaussians():
    n, degree = 4, 1
    k = (degree + 1) ** 2
    rest = 3 * (k - 1)
    disk = {}
    disk["x"] = np.array([0.0, 1.5, -2.25, 0.1], "f4")
    disk["y"] = np.array([1.0, 0.5, 0.25, 0.2], "f4")
    disk["z"] = np.array([-1.0, 2.0, 3.0, 0.3], "f4")
    for c in range(3):
        disk[f"n{'xyz'[c]}"] = np.full(n, 0.5 + c, "f4")  # non-zero normals: the reader drops them
    for c in range(3):
        disk[f"f_dc_{c}"] = np.array([0.1 * c + r for r in range(n)], "f4")
    for j in range(rest):
        # Row r, on-disk f_rest_j = r + (j + 1) / 100: each value names its own index.
        disk[f"f_rest_{j}"] = np.array([r + (j + 1) / 100 for r in range(n)], "f4")
    disk["opacity"] = np.array([-1.0, 0.0, 2.5, 4.0], "f4")
    for c in range(3):
        disk[f"scale_{c}"] = np.array([-3.0 - c, -4.0, -5.5, -2.0 + c], "f4")
    quats = np.array([[2.0, 0.0, 0.0, 0.0], [0.0, 3.0, 4.0, 0.0], [1.0, 1.0, 1.0, 1.0], [0.3, -0.2, 0.1, 0.9]],
                     "f4")
    for c in range(4):
        disk[f"rot_{c}"] = quats[:, c].copy()
    disk["part"] = np.array([0, 3, 5, 1], "u1")
    disk["bind_face"] = np.array([0, 13775, -1, 42], "i4")
    disk["bind_b0"] = np.array([0.25, 0.5, 0.0, 1.0 / 3.0], "f4")
    disk["bind_b1"] = np.array([0.25, 0.125, 1.0, 1.0 / 3.0], "f4")
    disk["bind_offset"] = np.array([0.0, 0.01, -0.02, 0.005], "f4")
    disk["confidence"] = np.array([0.9, 0.8, 0.7, 0.6], "f4")
    disk["segment_id"] = np.array([7, 65535, 0, 300], "u2")

    names = list(disk.keys())
    order = list(np.random.default_rng(7).permutation(names))
    arr = np.empty(n, dtype=[(name, disk[name].dtype.str) for name in order])
    for name in order:
        arr[name] = disk[name]
    PlyData([PlyElement.describe(arr, "vertex")], text=False, byte_order="<",
            comments=["3DGS fixture, degree 1, shuffled"]).write(os.path.join(OUT, "gauss_deg1_shuffled.ply"))

    # The in-memory layout, computed here independently: sh[(i*K + kk)*3 + c], disk f_rest channel-major.
    sh = np.zeros((n, k, 3), "f4")
    for c in range(3):
        sh[:, 0, c] = disk[f"f_dc_{c}"]
        for kk in range(1, k):
            sh[:, kk, c] = disk[f"f_rest_{c * (k - 1) + kk - 1}"]
    q64 = quats.astype("f8")
    qn = (q64 / np.sqrt((q64 * q64).sum(axis=1, keepdims=True))).astype("f4")
    return {
        "count": n,
        "sh_degree": degree,
        "comments": ["3DGS fixture, degree 1, shuffled"],
        "property_order": order,
        "disk": {name: disk[name].tolist() for name in names},
        "means": np.stack([disk["x"], disk["y"], disk["z"]], 1).ravel().tolist(),
        "sh": sh.ravel().tolist(),
        "opacities": disk["opacity"].tolist(),
        "log_scales": np.stack([disk[f"scale_{c}"] for c in range(3)], 1).ravel().tolist(),
        "quats": qn.ravel().tolist(),
        "extras": ["confidence", "segment_id"],
    }


def main():
    os.makedirs(OUT, exist_ok=True)
    expected = {"mesh": mesh(), "gauss_deg1_shuffled": gaussians()}
    with open(os.path.join(OUT, "expected.json"), "w") as f:
        json.dump(expected, f, indent=1)
        f.write("\n")
    total = sum(os.path.getsize(os.path.join(OUT, x)) for x in os.listdir(OUT))
    print(f"make_ply_fixtures: wrote {OUT} ({total} bytes)", file=sys.stderr)


if __name__ == "__main__":
    main()
