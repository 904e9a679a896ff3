#!/usr/bin/env python3
"""Independent LBS golden for the default body model (data/body/anny_smpl.npz).

Builds smplx's SMPL layer from the npz arrays (passed through `data_struct=`, exactly as
smplx reads an official SMPL pickle), poses it with 10 seeded random poses and writes
tests/data/body/lbs_golden.npz for the C++ skinning tests. CI never runs this script (it
needs torch + smplx); its output is committed.

How to run:
    python scripts/make_lbs_golden.py [--model data/body/anny_smpl.npz]
                                      [--out tests/data/body/lbs_golden.npz] [--seed 0]

Sampling (numpy default_rng(seed)): global_orient and body_pose axis-angle ~ N(0, 0.5^2)
rad per component, betas ~ N(0, 1) (10), trans ~ N(0, 0.1^2) m.

Golden keys: poses (10,72) f8 (global orient first, then 23 body joints, SMPL order),
betas (10,10) f8, trans (10,3) f8, vertex_ids (2000,) i8, vertices (10,2000,3) f8,
joints (10,24,3) f8, smplx_version (U).
Vertices are stored for a fixed seeded subset of 2000 vertex indices (`vertex_ids`,
sorted, drawn without replacement by default_rng(seed + 1)) because the full
10 x V x 3 float64 array would be ~3 MB compressed. `joints` are smplx's posed 24 SMPL
joints (the first 24 of its joint output, before the extra vertex joints), with trans.

The math (standard SMPL, which the C++ side implements):
    v_shaped = v_template + shapedirs . beta;  J = J_regressor . v_shaped
    (posedirs are zero here; pose blend shapes add nothing)
    R_k = Rodrigues(pose_k);  G_0 = [R_0 | J_0];  G_k = G_parent . [R_k | J_k - J_parent]
    v = sum_k w_k G_k [I | -J_k] [v_shaped; 1]  + trans;  joints = G_k[:, 3] + trans
The script checks a plain numpy implementation of this against smplx (< 1e-6 m).
"""
import argparse
import importlib.metadata
import os
import sys

import numpy as np
import torch
import smplx


class Struct:
    def __init__(self, **kw):
        self.__dict__.update(kw)


def rodrigues(r):
    th = np.linalg.norm(r)
    if th < 1e-12:
        return np.eye(3)
    k = r / th
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * (K @ K)


def numpy_lbs(m, pose, beta, trans):
    parents = m["kintree_table"][0].astype(np.int64)
    v_shaped = m["v_template"] + np.einsum("vck,k->vc", m["shapedirs"], beta)
    J = m["J_regressor"] @ v_shaped
    n = J.shape[0]
    G = np.zeros((n, 4, 4))
    for k in range(n):
        L = np.eye(4)
        L[:3, :3] = rodrigues(pose[3 * k:3 * k + 3])
        L[:3, 3] = J[k] - (J[parents[k]] if k > 0 else 0.0)
        G[k] = L if k == 0 else G[parents[k]] @ L
    A = G.copy()
    A[:, :3, 3] -= np.einsum("kij,kj->ki", G[:, :3, :3], J)  # G_k [I | -J_k]
    T = np.einsum("vk,kij->vij", m["weights"], A)
    v = np.einsum("vij,vj->vi", T[:, :3, :3], v_shaped) + T[:, :3, 3]
    return v + trans, G[:, :3, 3] + trans


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    root = os.path.normpath(os.path.join(here, ".."))
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", default=os.path.join(root, "data", "body", "anny_smpl.npz"))
    ap.add_argument("--out", default=os.path.join(root, "tests", "data", "body", "lbs_golden.npz"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--count", type=int, default=10)
    ap.add_argument("--subset", type=int, default=2000)
    args = ap.parse_args()

    npz = np.load(args.model)
    m = {k: npz[k].astype(np.float64) for k in
         ("v_template", "shapedirs", "posedirs", "J_regressor", "weights")}
    m["kintree_table"] = npz["kintree_table"]
    m["f"] = npz["f"]
    V = m["v_template"].shape[0]

    # smplx reads: shapedirs (V,3,B), posedirs (V,3,207) -> reshaped (V*3,207).T inside,
    # J_regressor dense (24,V), weights (V,24), kintree_table[0] as parents (root forced
    # to -1), f, v_template.
    ds = Struct(v_template=m["v_template"], shapedirs=m["shapedirs"], posedirs=m["posedirs"],
                J_regressor=m["J_regressor"], weights=m["weights"],
                kintree_table=m["kintree_table"], f=m["f"])
    body = smplx.SMPL(model_path="", data_struct=ds, num_betas=10, dtype=torch.float64,
                      batch_size=args.count)

    rng = np.random.default_rng(args.seed)
    poses = rng.normal(0.0, 0.5, size=(args.count, 72))
    betas = rng.normal(0.0, 1.0, size=(args.count, 10))
    trans = rng.normal(0.0, 0.1, size=(args.count, 3))
    vids = np.sort(np.random.default_rng(args.seed + 1).choice(V, size=min(args.subset, V),
                                                               replace=False)).astype(np.int64)

    with torch.no_grad():
        out = body(betas=torch.from_numpy(betas), global_orient=torch.from_numpy(poses[:, :3]),
                   body_pose=torch.from_numpy(poses[:, 3:]), transl=torch.from_numpy(trans))
    verts = out.vertices.numpy()
    joints = out.joints[:, :24].numpy()

    dv = dj = 0.0
    for i in range(args.count):
        v, j = numpy_lbs(m, poses[i], betas[i], trans[i])
        dv = max(dv, np.abs(v - verts[i]).max())
        dj = max(dj, np.abs(j - joints[i]).max())
    print(f"smplx {importlib.metadata.version('smplx')}; V = {V}")
    print(f"numpy LBS vs smplx: max |dv| = {dv:.3e} m, max |dJ| = {dj:.3e} m")
    assert dv < 1e-6 and dj < 1e-6, "numpy LBS disagrees with smplx"

    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    np.savez_compressed(
        args.out, poses=poses, betas=betas, trans=trans, vertex_ids=vids,
        vertices=verts[:, vids].astype(np.float64), joints=joints.astype(np.float64),
        smplx_version=np.array(importlib.metadata.version("smplx")))
    print(f"wrote {args.out}: {os.path.getsize(args.out)} bytes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
