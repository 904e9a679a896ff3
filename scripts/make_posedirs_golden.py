#!/usr/bin/env python3
"""Independent golden for the pose and shape blend shapes: a small random SMPL-layout model with non-zero
`posedirs` (the default body has none) posed by smplx's SMPL layer.

Writes tests/data/body/random_smpl.npz (the model, official layout: kintree_table uint32 with the root's parent
2^32-1, float64 arrays) and tests/data/body/random_smpl_golden.npz (poses (8,72), betas (8,10), trans (8,3),
vertices (8,V,3), joints (8,24,3), smplx_version). CI never runs it (torch + smplx); the outputs are committed.

    python scripts/make_posedirs_golden.py [--seed 0]
"""
import argparse
import importlib.metadata
import os
import sys

import numpy as np
import torch
import smplx

PARENTS = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21]


class NoExtraJoints(torch.nn.Module):
    """smplx appends joints picked by SMPL-topology vertex ids, which this 60-vertex model lacks."""

    def forward(self, vertices, joints):
        return joints


class Struct:
    def __init__(self, **kw):
        self.__dict__.update(kw)


def main():
    root = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    J, V, B, N = 24, 60, 10, 8

    joints = rng.normal(0, 0.3, (J, 3))
    owner = np.concatenate([np.arange(J), rng.integers(0, J, V - J)])  # every joint owns a vertex
    v_template = joints[owner] + rng.normal(0, 0.05, (V, 3))
    weights = np.zeros((V, J))
    for v in range(V):  # each vertex skinned to its owner and its owner's parent
        p = PARENTS[owner[v]]
        w = rng.uniform(0.5, 1.0)
        weights[v, owner[v]] = w if p >= 0 else 1.0
        if p >= 0:
            weights[v, p] = 1.0 - w
    j_regressor = rng.uniform(0, 1, (J, V)) * (owner[None, :] == np.arange(J)[:, None])
    j_regressor /= j_regressor.sum(1, keepdims=True)
    shapedirs = rng.normal(0, 0.02, (V, 3, B))
    posedirs = rng.normal(0, 0.02, (V, 3, 9 * (J - 1)))
    faces = np.stack([np.arange(V - 2), np.arange(1, V - 1), np.arange(2, V)], 1).astype(np.int64)
    kintree = np.array([[p if p >= 0 else 2**32 - 1 for p in PARENTS], list(range(J))], np.uint32)

    model_path = os.path.join(root, "tests", "data", "body", "random_smpl.npz")
    np.savez_compressed(model_path, v_template=v_template, f=faces, shapedirs=shapedirs, posedirs=posedirs,
                        J_regressor=j_regressor, weights=weights, kintree_table=kintree)

    ds = Struct(v_template=v_template, shapedirs=shapedirs, posedirs=posedirs, J_regressor=j_regressor,
                weights=weights, kintree_table=kintree.astype(np.int64), f=faces)
    body = smplx.SMPL(model_path="", data_struct=ds, num_betas=B, dtype=torch.float64, batch_size=N)
    body.vertex_joint_selector = NoExtraJoints()
    poses = rng.normal(0, 0.6, (N, 72))
    betas = rng.normal(0, 1, (N, B))
    trans = rng.normal(0, 0.2, (N, 3))
    with torch.no_grad():
        out = body(betas=torch.from_numpy(betas), global_orient=torch.from_numpy(poses[:, :3]),
                   body_pose=torch.from_numpy(poses[:, 3:]), transl=torch.from_numpy(trans))
    golden_path = os.path.join(root, "tests", "data", "body", "random_smpl_golden.npz")
    np.savez_compressed(golden_path, poses=poses, betas=betas, trans=trans, vertices=out.vertices.numpy(),
                        joints=out.joints[:, :24].numpy(),
                        smplx_version=np.array(importlib.metadata.version("smplx")))
    # Sanity: the pose blend shapes matter (a zero-posedirs model moves the vertices by more than 1 mm).
    ds.posedirs = np.zeros_like(posedirs)
    flat = smplx.SMPL(model_path="", data_struct=ds, num_betas=B, dtype=torch.float64, batch_size=N)
    flat.vertex_joint_selector = NoExtraJoints()
    with torch.no_grad():
        v0 = flat(betas=torch.from_numpy(betas), global_orient=torch.from_numpy(poses[:, :3]),
                  body_pose=torch.from_numpy(poses[:, 3:]), transl=torch.from_numpy(trans)).vertices.numpy()
    print(f"pose blend shapes move vertices by up to {np.abs(v0 - out.vertices.numpy()).max():.4f} m")
    print(f"wrote {model_path} ({os.path.getsize(model_path)} B), {golden_path} ({os.path.getsize(golden_path)} B)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
